"""The board's faults by name, from the telemetry stream and the link counters (pure).

The driver's ``/diagnostics`` and the ``doctor`` report the same names (the package README,
"Faults by name"):

- from the firmware's flags: ``JOINT_LIMIT``, ``DRIVER_FAULT`` (flag OVERCURRENT, a driver's
  nFAULT), ``LOW_VOLTAGE`` (below the firmware's 6 V), ``WATCHDOG``, ``ESTOP``, and since
  protocol 3 ``RUNAWAY`` (the firmware tripped a joint running away from its setpoint: an
  encoder or a motor wired the wrong way round), ``UNDERVOLTAGE`` (the bus below the battery's
  cutoff, ``supply.cutoff_voltage``: a trip) and ``CURRENT_OFFSET`` (a current off zero with
  the motors off);
- from the samples: ``BATTERY_LOW`` (bus at rest below the robot file's ``supply.low_voltage``),
  ``CURRENT_OFFSET`` (a current reading with the motors off: which sensor, by how much),
  ``DRIVE_REVERSED`` (held at 0, a joint stays far out while its motor pushes it back: an
  encoder or a motor wired the wrong way round, which only the doctor's hand test tells apart;
  a protocol 3 firmware trips RUNAWAY long before);
- from the handshake: ``FIRMWARE_OLD`` (a firmware build older than the driver's
  ``min_firmware_build``);
- from the link: ``VERSION_MISMATCH``, ``FRAME_ERRORS`` (rejected frames or sequence gaps),
  ``LINK_LOST`` (the port vanished or went silent: a USB unplug), each held for
  :data:`EVENT_HOLD` after it happened.

:class:`HealthMonitor.update` runs on the reader thread for every TELEMETRY frame (1 kHz): a
few comparisons, no allocation.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

from trident_driver.messages import AbortReason, StatusFlag, Telemetry

CURRENT_OFFSET_MAX = 0.1  # [A] |current| with the motors off: the sensors' zero is ~10 mA
REVERSED_ANGLE = 0.5  # [rad] held at 0, a joint this far out ...
REVERSED_DUTY = 0.3  # ... while its motor pushes back this hard ...
REVERSED_TIME = 0.3  # [s] ... this long: the loop pushes the wrong way (a sound joint is back)
REST_FILTER = 0.02  # per sample: the at-rest averages follow over ~50 samples
EVENT_HOLD = 5.0  # [s] a link event stays listed this long

_ENABLED, _ACTIVE = int(StatusFlag.ENABLED), int(StatusFlag.PULSE_ACTIVE)
FLAG_FAULTS = (  # StatusFlag bit -> fault name, in report order
    (StatusFlag.JOINT_LIMIT, 'JOINT_LIMIT'), (StatusFlag.OVERCURRENT, 'DRIVER_FAULT'),
    (StatusFlag.RUNAWAY, 'RUNAWAY'), (StatusFlag.UNDERVOLTAGE, 'UNDERVOLTAGE'),
    (StatusFlag.LOW_VOLTAGE, 'LOW_VOLTAGE'), (StatusFlag.CURRENT_OFFSET, 'CURRENT_OFFSET'),
    (StatusFlag.WATCHDOG, 'WATCHDOG'), (StatusFlag.ESTOP, 'ESTOP'))
FLAG_ADVICE = {  # what to do, after "firmware flag NAME"
    'JOINT_LIMIT': 'a joint is beyond its limit; move it back by hand',
    'DRIVER_FAULT': 'a motor driver reports overcurrent or overtemperature; check the motor '
                    'wiring, let it cool',
    'RUNAWAY': 'the firmware tripped a joint running away from its setpoint against its '
               'torque: an encoder or a motor wired the wrong way round (the driver log names '
               'the joint); run doctor, then swap the encoder A/B or the motor leads',
    'UNDERVOLTAGE': 'the bus is below the battery cutoff: the motors stay off; charge the '
                    'battery',
    'CURRENT_OFFSET': 'a current sensor reads off zero with the motors off; re-zero it '
                      '(power-cycle at rest)',
}
TRIPS = ('JOINT_LIMIT', 'DRIVER_FAULT', 'RUNAWAY', 'UNDERVOLTAGE')  # kept as last_trip
ERRORS = frozenset({'JOINT_LIMIT', 'DRIVER_FAULT', 'LOW_VOLTAGE', 'VERSION_MISMATCH',
                    'DRIVE_REVERSED', 'RUNAWAY', 'UNDERVOLTAGE', 'FIRMWARE_OLD'})
# diagnostics level ERROR; the others WARN


def flag_names(flags: int) -> list[str]:
    """Return the names of the StatusFlag bits set in ``flags``."""
    return [f.name for f in StatusFlag if flags & f and f.name]


def trip_cause(flags: int) -> str:
    """Return why the firmware turned the motors off, from the flags it then reports.

    The names of :class:`~trident_driver.messages.AbortReason`: a trip without a running pulse
    sends no PULSE_EVENT, but the flags still tell.
    """
    if flags & StatusFlag.WATCHDOG:
        return AbortReason.WATCHDOG.name
    if flags & StatusFlag.ESTOP:
        return AbortReason.ESTOP.name
    if flags & StatusFlag.RUNAWAY:  # latched by the trip, as WATCHDOG is
        return AbortReason.RUNAWAY.name
    if flags & StatusFlag.OVERCURRENT:
        return AbortReason.DRIVER_FAULT.name
    if flags & StatusFlag.JOINT_LIMIT:
        return AbortReason.JOINT_LIMIT.name
    if flags & StatusFlag.UNDERVOLTAGE:
        return AbortReason.UNDERVOLTAGE.name
    if not flags & StatusFlag.HANDSHAKE:
        return 'SESSION_CLOSED'
    return AbortReason.DISABLED.name


@dataclass
class HealthMonitor:
    """Named faults of one board; reset at each new session."""

    counts_per_rev: float = 909.72
    low_voltage: float = 10.5  # [V] robot file supply.low_voltage
    min_build: int = 0  # oldest acceptable firmware build, 0 = any
    firmware_build: int = 0  # of the board in session
    flags: int = 0
    bus_voltage: float = math.nan  # [V] last sample
    rest_current: list[float] = field(default_factory=lambda: [0.0, 0.0])  # [A] motors off
    rest_bus: float = math.nan  # [V] filtered, motors off
    reversed: list[bool] = field(default_factory=lambda: [False, False])
    last_trip: str = ''
    _out_since: list[int | None] = field(default_factory=lambda: [None, None])  # fw us
    _rest_samples: int = 0
    _events: dict[str, tuple[int, float]] = field(default_factory=dict)  # count, when [s]

    def reset(self, counts_per_rev: float, firmware_build: int = 0) -> None:
        """Forget the last board's state (a new VERSION)."""
        self.counts_per_rev, self.firmware_build = counts_per_rev, firmware_build
        self.flags, self.bus_voltage, self.rest_bus = 0, math.nan, math.nan
        self.rest_current = [0.0, 0.0]
        self.reversed = [False, False]
        self._out_since = [None, None]
        self._rest_samples = 0
        self.last_trip = ''

    def update(self, t: Telemetry) -> None:
        """Account one TELEMETRY sample (reader thread)."""
        self.flags, self.bus_voltage = t.flags, t.bus_voltage
        if not t.flags & _ENABLED:
            # Motors coast: a current is the sensor's offset, the bus is the battery at rest.
            a = 1.0 if self._rest_samples == 0 else REST_FILTER
            self._rest_samples += 1
            self.rest_current[0] += a * (t.current1 - self.rest_current[0])
            self.rest_current[1] += a * (t.current2 - self.rest_current[1])
            self.rest_bus = t.bus_voltage if a == 1.0 else self.rest_bus + a * (
                t.bus_voltage - self.rest_bus)
            self._out_since = [None, None]
            return
        if t.flags & _ACTIVE:  # a pulse commands gamma_c != 0: only judged when held at 0
            self._out_since = [None, None]
            return
        scale = 2.0 * math.pi / self.counts_per_rev
        for j, (count, duty) in enumerate(((t.count1, t.duty1), (t.count2, t.duty2))):
            gamma = count * scale
            if abs(gamma) > REVERSED_ANGLE and abs(duty) > REVERSED_DUTY and gamma * duty < 0:
                since = self._out_since[j]
                if since is None:
                    self._out_since[j] = t.fw_time_us
                elif ((t.fw_time_us - since) & 0xFFFFFFFF) * 1e-6 >= REVERSED_TIME:
                    self.reversed[j] = True
            else:
                self._out_since[j] = None

    def enabled(self) -> None:
        """Note an acknowledged ENABLE: the trip is cleared, the drive judged afresh."""
        self.last_trip = ''
        self.reversed = [False, False]
        self._out_since = [None, None]

    def tripped(self, cause: str) -> None:
        """Note the cause of a firmware trip (executor, see :func:`trip_cause`)."""
        self.last_trip = cause

    def event(self, name: str, count: int, now: float) -> None:
        """Report a link counter; a change lists ``name`` for :data:`EVENT_HOLD` seconds."""
        before = self._events.get(name)
        if before is None:
            self._events[name] = (count, -math.inf)
        elif count != before[0]:
            self._events[name] = (count, now)

    def faults(self, now: float) -> dict[str, str]:
        """Return the faults present now, name -> what was seen and what to do."""
        out: dict[str, str] = {}
        for bit, name in FLAG_FAULTS:
            if self.flags & bit:
                out[name] = f'firmware flag {bit.name}'
                if name in FLAG_ADVICE:
                    out[name] += f': {FLAG_ADVICE[name]}'
        if self.last_trip in TRIPS and self.last_trip not in out:
            out[self.last_trip] = 'the last trip of the motors (cleared now)'
        if self.firmware_build < self.min_build:
            out['FIRMWARE_OLD'] = (f'firmware build {self.firmware_build} is older than '
                                   f'{self.min_build} (min_firmware_build): flash the current '
                                   'firmware (firmware/trident_teensy/README.md)')
        if self.rest_bus < self.low_voltage:
            out['BATTERY_LOW'] = (f'bus {self.rest_bus:.2f} V at rest, below '
                                  f'{self.low_voltage:.2f} V: charge the battery')
        for j in range(2):
            if abs(self.rest_current[j]) > CURRENT_OFFSET_MAX:
                if out.get('CURRENT_OFFSET', '').startswith('firmware flag'):
                    out['CURRENT_OFFSET'] = ''  # the readings below say the same, per joint
                out.setdefault('CURRENT_OFFSET', '')
                out['CURRENT_OFFSET'] += (
                    f'joint {j + 1} reads {self.rest_current[j]:+.3f} A with the motors off '
                    f'(|i| <= {CURRENT_OFFSET_MAX} A); re-zero the sensor (power-cycle at '
                    'rest). ')
            if self.reversed[j]:
                out.setdefault('DRIVE_REVERSED', '')
                out['DRIVE_REVERSED'] += (
                    f'joint {j + 1} stays out while its motor pushes it back: encoder or '
                    'motor wired the wrong way round (run doctor). ')
        for name, (_, when) in self._events.items():
            if now - when <= EVENT_HOLD:
                out[name] = f'{now - when:.1f} s ago'
        return {k: v.strip() for k, v in out.items()}
