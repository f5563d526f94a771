"""The board doctor: a first-day check of a Trident board over its serial port (library).

``ros2 run trident_driver doctor`` (:mod:`trident_driver.doctor_cli`) is the command line
around :func:`run_checks`. Each check gives one :class:`CheckResult`: PASS, WARN or FAIL with
the measured value, the expected range and, on a failure, the fault's name (the names of
:mod:`trident_driver.health`, as the driver's ``/diagnostics`` reports them, and a few the
doctor alone can tell) and what to do. The package README ("doctor") lists the checks.

No rclpy: the doctor talks to the firmware directly (the driver must not hold the port). The
hand steps ask a :class:`Hand` to move a joint: a person at a prompt
(:class:`PromptHand`), or the emulator through its control socket (:class:`EmulatorHand`).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import math
import os
import queue
import socket
import statistics
import time
from typing import Protocol

from trident_common.robot import Robot, default_robot
from trident_driver.framing import Packet
from trident_driver.health import CURRENT_OFFSET_MAX
from trident_driver.messages import (
    PROTOCOL_VERSION,
    Ack,
    Config,
    Disable,
    Enable,
    ErrorCode,
    Estop,
    Gains,
    Log,
    Message,
    Nack,
    Phase,
    PulseCmd,
    StatusFlag,
    Telemetry,
)
from trident_driver.session import FirmwareInfo, HostSession, LinkState
from trident_driver.transport import PortEventKind, SerialTransport, TransportError

TEENSY_USB_IDS = ((0x16C0, 0x0483),)  # PJRC Teensy in USB Serial mode (vendor, product)
PASS, WARN, FAIL = 'PASS', 'WARN', 'FAIL'
RATE_HZ = 200  # [Hz] telemetry rate the doctor configures
RATE_TOLERANCE = 0.02  # relative, on the firmware clock
CLOCK_TOLERANCE = 0.005  # relative: firmware clock against the host clock
ZERO_ANGLE = math.radians(5.0)  # [rad] "switch on with the body straight"
WATCHDOG_SLACK = (-0.005, 0.1)  # [s] around watchdog_ms: host scheduling and the USB delay
HAND_ANGLE = math.pi / 2  # [rad] the hand step: against the + stop (90 deg)
HAND_TOLERANCE = math.radians(8.0)  # [rad] a hand on a stop, and the stop's give
HAND_TIMEOUT = 30.0  # [s] for a joint to be moved by hand
HAND_SETTLE = 100  # samples (0.5 s at 200 Hz) ...
HAND_SPREAD = math.radians(1.0)  # [rad] ... within this: the hand holds the joint still
NUDGE = dict(gamma_max=math.radians(15.0), omega_c=1.0, omega_e=1.0, rest_time=0.0)  # [rad, s]
NUDGE_TIME = 0.3  # [s] watched (the compression takes 0.26 s): a wrong sign cannot run far
NUDGE_MOVE = math.radians(1.0)  # [rad] the joint must move at least this far
NUDGE_AGREE = 0.3  # duty * dgamma over its magnitude: a joint the other one drags is in between
NUDGE_CURRENT = 0.02  # [A] the current must rise at least this far over its rest value


class DoctorError(RuntimeError):
    """The doctor cannot start (no port found, port unusable)."""


@dataclass(frozen=True)
class CheckResult:
    """One line of the doctor's report."""

    name: str
    verdict: str  # PASS, WARN or FAIL
    measured: str
    expected: str
    fault: str = ''  # the fault's name when not PASS (health.py's names where they apply)
    advice: str = ''  # what to do

    def line(self) -> str:
        """Return the report line: verdict, check, measured value, expected range, advice."""
        text = f'{self.verdict:4} {self.name:<18} {self.measured} (expected {self.expected})'
        if self.fault:
            text += f' [{self.fault}]'
        if self.advice:
            text += f': {self.advice}'
        return text


def candidate_ports() -> list[str]:
    """Return the serial ports with a Teensy's USB ids (pyserial's list_ports), sorted."""
    from serial.tools import list_ports

    return sorted(p.device for p in list_ports.comports()
                  if (p.vid, p.pid) in TEENSY_USB_IDS)


def find_port(given: str = '') -> str:
    """Return ``given``, or the one Teensy port attached.

    :raises DoctorError: naming the candidates when there is none or more than one.
    """
    if given:
        if not os.path.exists(given):
            raise DoctorError(f'serial port {given} does not exist')
        return given
    ports = candidate_ports()
    ids = ', '.join(f'{v:04x}:{p:04x}' for v, p in TEENSY_USB_IDS)
    if not ports:
        raise DoctorError(f'no serial port with the Teensy USB ids {ids}: is the board '
                          'plugged in (USB Type: Serial)? Or give --port')
    if len(ports) > 1:
        raise DoctorError(f'{len(ports)} Teensy ports ({", ".join(ports)}): choose one with '
                          '--port')
    return ports[0]


class Hand(Protocol):
    """Moves a joint with the motors off (a person, or the emulator)."""

    def move(self, joint: int, degrees: float, text: str) -> None:
        """Move ``joint`` (1 or 2) to about ``degrees``; ``text`` is what a person reads."""

    def release(self, joint: int) -> None:
        """Let go of ``joint``."""


@dataclass
class PromptHand:
    """A person at the terminal: each step is a prompt answered with Enter."""

    ask: Callable[[str], str] = input

    def move(self, joint: int, degrees: float, text: str) -> None:
        """Print the step and wait for Enter."""
        self.ask(f'{text}, then press Enter: ')

    def release(self, joint: int) -> None:
        """Nothing to do: the person lets go."""


def emulator_command(path: str, command: str, timeout: float = 2.0) -> str:
    """Send one command line to ``teensy_emulator --control PATH``; return its reply.

    The emulator's control socket (trident_emulator.control): one line each way.

    :raises DoctorError: if the emulator refused the command or does not answer.
    """
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
            sock.settimeout(timeout)
            sock.connect(path)
            sock.sendall(command.encode() + b'\n')
            reply = sock.makefile('rb').readline().decode(errors='replace').strip()
    except OSError as err:
        raise DoctorError(f'emulator control {path}: {err}') from None
    if not reply.startswith('ok'):
        raise DoctorError(f'emulator refused {command!r}: {reply}')
    return reply


@dataclass
class EmulatorHand:
    """The emulator's hand (``teensy_emulator --control PATH``)."""

    path: str

    def move(self, joint: int, degrees: float, text: str) -> None:
        """Tell the emulator to hold ``joint`` at ``degrees``."""
        emulator_command(self.path, f'hold-joint {joint} {degrees:g}')

    def release(self, joint: int) -> None:
        """Tell the emulator to let go."""
        emulator_command(self.path, f'release {joint}')


@dataclass
class BoardLink:
    """A synchronous protocol session with the board: the doctor's side of the wire."""

    port: str
    session: HostSession = field(default_factory=HostSession)
    telemetry: list[tuple[float, Telemetry]] = field(default_factory=list)  # (arrival, frame)
    logs: list[Log] = field(default_factory=list)
    replies: dict[tuple[int, int], Ack | Nack] = field(default_factory=dict)  # (type, seq)
    heartbeats: bool = True  # False: let the firmware watchdog trip
    last_heartbeat: float = -math.inf  # [s] when the last HEARTBEAT was written
    port_closes: int = 0
    transport: SerialTransport | None = None

    def open(self) -> None:
        """Start the reader thread (it opens the port, and reopens it after an unplug)."""
        self.transport = SerialTransport(self.port, lambda: None)
        self.transport.start()

    def close(self) -> None:
        """Disable the motors if the port is there, and stop."""
        if self.transport is not None:
            if self.transport.is_open:
                self.send(Disable())
            self.transport.stop()

    @property
    def framing_errors(self) -> int:
        """Return the frames the host rejected (CRC, COBS, length)."""
        return self.transport.deframer.stats.errors if self.transport else 0

    def send(self, message: Message) -> int:
        """Write ``message``; return its sequence number (-1 if the port is not writable)."""
        frame = self.session.frame(message)
        try:
            self.transport.write(frame)
        except TransportError:
            return -1
        return self.session.last_tx_seq

    def pump(self, timeout: float) -> None:
        """Handle the reader's events for up to ``timeout`` s, sending heartbeats meanwhile."""
        end = time.monotonic() + timeout
        # What the reader queued meanwhile first (a person at a prompt blocks the pumping for
        # seconds): the link is judged by those frames, not by the time since the last pump.
        while True:
            try:
                self._on_event(self.transport.events.get_nowait())
            except queue.Empty:
                break
        while True:
            now = time.monotonic()
            frames, _ = self.session.poll(now)
            if frames and not self.heartbeats and self.session.state is LinkState.UP:
                frames = b''  # HELLOs only while the link is down; no HEARTBEAT
            if frames:
                try:
                    self.transport.write(frames)
                    if self.session.state is LinkState.UP:
                        self.last_heartbeat = now
                except TransportError:
                    pass
            left = end - now
            if left <= 0:
                return
            try:
                event = self.transport.events.get(timeout=min(left, 0.01))
            except queue.Empty:
                continue
            self._on_event(event)

    def _on_event(self, event: object) -> None:
        if event.kind is PortEventKind.OPENED:
            try:
                self.transport.write(self.session.opened(event.time))
            except TransportError:
                pass
        elif event.kind is PortEventKind.CLOSED:
            self.port_closes += 1
            self.session.closed(event.reason)
        elif event.kind is PortEventKind.ABSENT:
            self.session.closed(event.reason)
        elif event.kind is PortEventKind.PACKETS:
            for packet in event.packets:
                self._on_packet(packet, event.time)

    def _on_packet(self, packet: Packet, now: float) -> None:
        message = self.session.receive(packet, now)
        if isinstance(message, Telemetry):
            self.telemetry.append((now, message))
        elif isinstance(message, Log):
            self.logs.append(message)
        elif isinstance(message, Ack):
            self.replies[(message.acked_type, message.acked_seq)] = message
        elif isinstance(message, Nack):
            self.replies[(message.nacked_type, message.nacked_seq)] = message

    def wait(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Pump until ``predicate()`` holds or ``timeout`` s pass; return it."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() >= end:
                return False
            self.pump(0.01)
        return True

    def command(self, message: Message, timeout: float = 1.0) -> Ack | Nack | None:
        """Send ``message`` and return the firmware's ACK or NACK (None: no reply)."""
        seq = self.send(message)
        key = (int(message.TYPE), seq)
        if seq < 0 or not self.wait(lambda: key in self.replies, timeout):
            return None
        return self.replies[key]

    def samples(self, seconds: float) -> list[tuple[float, Telemetry]]:
        """Collect ``seconds`` of telemetry; return it (arrival, frame)."""
        start = len(self.telemetry)
        self.pump(seconds)
        return self.telemetry[start:]

    def latest(self) -> Telemetry | None:
        """Return the last telemetry frame (None before any)."""
        return self.telemetry[-1][1] if self.telemetry else None


def _gamma(count: int, info: FirmwareInfo) -> float:
    return count * 2.0 * math.pi / info.counts_per_rev


def _deg(rad: float) -> str:
    return f'{math.degrees(rad):+.1f} deg'


@dataclass
class Doctor:
    """The checks, in order; each appends to :attr:`results`."""

    link: BoardLink
    robot: Robot = field(default_factory=default_robot)
    min_build: int = 0
    hand: Hand | None = None  # None: skip the hand steps
    motors: bool = False  # the small-torque nudge (after the caller's confirmation)
    echo: Callable[[str], None] = lambda _line: None
    results: list[CheckResult] = field(default_factory=list)
    info: FirmwareInfo | None = None
    _rest: tuple[float, float] = (0.0, 0.0)  # [A] current offsets at rest
    _baseline: tuple[int, int, int, int] = (0, 0, 0, 0)  # link counters at the handshake
    _encoder_sign: list[int] = field(default_factory=lambda: [1, 1])
    _runaway_joint: int = 0  # the joint the firmware's RUNAWAY trip named (0: none)

    def add(self, result: CheckResult) -> CheckResult:
        """Record ``result`` and echo its line."""
        self.results.append(result)
        self.echo(result.line())
        return result

    @property
    def failed(self) -> bool:
        """Return True if any check failed."""
        return any(r.verdict == FAIL for r in self.results)

    def faults(self, verdict: str = FAIL) -> list[str]:
        """Return the fault names of the checks with ``verdict``, in order, once each."""
        return list(dict.fromkeys(r.fault for r in self.results
                                  if r.fault and r.verdict == verdict))

    def run(self) -> list[CheckResult]:
        """Run every check; stop early only when there is no usable session."""
        if not self.check_handshake():
            return self.results
        self.check_identity()
        self.check_telemetry()
        self.check_at_rest()
        self.check_watchdog()
        self.check_estop()
        self.check_link()
        if self.hand is not None:
            for joint in (1, 2):
                self.check_hand(joint)
        else:
            self.add(CheckResult('hand steps', WARN, 'skipped', 'both joints moved by hand',
                                 advice='run without --no-hand to check the encoders'))
        if self.motors:
            self.check_motors()
        else:
            self.add(CheckResult('motor nudge', WARN, 'skipped', 'with --motors',
                                 advice='run with --motors to check the motor signs'))
        self.check_link()
        return self.results

    # The checks

    def check_handshake(self, timeout: float = 3.0) -> bool:
        """HELLO -> VERSION; the protocol version must be this driver's."""
        link = self.link
        start = time.monotonic()
        link.wait(lambda: link.session.state in (LinkState.UP, LinkState.MISMATCH), timeout)
        state = link.session.state
        if state is LinkState.MISMATCH:
            self.add(CheckResult(
                'protocol version', FAIL, link.session.error.split(':')[0],
                f'protocol {PROTOCOL_VERSION}', 'VERSION_MISMATCH',
                'flash the firmware of this checkout (firmware/trident_teensy) or update '
                'trident_driver to match the board'))
            return False
        if state is not LinkState.UP:
            self.add(CheckResult(
                'handshake', FAIL, f'no VERSION within {timeout:g} s ({link.session.error})',
                'VERSION within 1 s', 'NO_HANDSHAKE',
                'is this the Teensy (USB Type: Serial) with the Trident firmware flashed? '
                'Is another program (driver_node, ModemManager) holding the port?'))
            return False
        self.info = info = link.session.firmware
        self.add(CheckResult('handshake', PASS, f'VERSION in {time.monotonic() - start:.2f} s',
                             f'within {timeout:g} s'))
        # What came before VERSION is another session's (frames the board queued while no
        # one read): the link is judged from here on.
        self._baseline = self._link_counts()
        self.add(CheckResult('protocol version', PASS, f'protocol {info.protocol_version}',
                             f'protocol {PROTOCOL_VERSION}'))
        return True

    def check_identity(self) -> None:
        """Firmware build, and the constants VERSION reports against the robot file."""
        info, robot = self.info, self.robot
        ok = info.firmware_build >= self.min_build
        self.add(CheckResult(
            'firmware build', PASS if ok else FAIL, str(info.firmware_build),
            f'>= {self.min_build}', '' if ok else 'FIRMWARE_OLD',
            '' if ok else 'flash the current firmware (firmware/trident_teensy/README.md)'))
        cpr = robot.counts_per_joint_rev
        ok = abs(info.counts_per_rev - cpr) <= 1e-3 * cpr
        self.add(CheckResult(
            'counts per rev', PASS if ok else FAIL, f'{info.counts_per_rev:.2f}',
            f'{cpr:.2f} (robot file)', '' if ok else 'ROBOT_FILE_MISMATCH',
            '' if ok else 'the firmware was built for another motor or encoder: regenerate '
            'robot_params.h from the robot file and flash it'))
        ok = abs(info.joint_limit_hi - robot.joint_limit) < 1e-4 and \
            abs(info.joint_limit_lo + robot.joint_limit) < 1e-4
        self.add(CheckResult(
            'joint limits', PASS if ok else FAIL,
            f'{_deg(info.joint_limit_lo)} .. {_deg(info.joint_limit_hi)}',
            f'+-{math.degrees(robot.joint_limit):.1f} deg (robot file)',
            '' if ok else 'ROBOT_FILE_MISMATCH',
            '' if ok else 'regenerate robot_params.h from the robot file and flash it'))

    def check_telemetry(self, seconds: float = 2.0) -> None:
        """TELEMETRY at the configured rate on the firmware clock; that clock against ours."""
        link = self.link
        link.command(Gains(0.0, 0.0))  # motors on in the checks below push nothing
        link.command(Config(RATE_HZ, round(self.robot.watchdog_timeout * 1e3)))
        link.pump(0.1)  # frames of the old rate still in flight
        frames = link.samples(seconds)
        if len(frames) < 10:
            self.add(CheckResult('telemetry rate', FAIL, f'{len(frames)} frames in '
                                 f'{seconds:g} s', f'{RATE_HZ} Hz', 'NO_TELEMETRY',
                                 'the firmware sends no TELEMETRY: reflash it'))
            return
        fw_span = ((frames[-1][1].fw_time_us - frames[0][1].fw_time_us) & 0xFFFFFFFF) * 1e-6
        rate = (len(frames) - 1) / fw_span if fw_span > 0 else math.inf
        ok = abs(rate / RATE_HZ - 1.0) <= RATE_TOLERANCE
        self.add(CheckResult('telemetry rate', PASS if ok else FAIL,
                             f'{rate:.1f} Hz (firmware clock)',
                             f'{RATE_HZ} Hz +-{RATE_TOLERANCE:.0%}',
                             '' if ok else 'TELEMETRY_RATE',
                             '' if ok else 'frames lost or the firmware tick is late: check '
                             'the USB cable, reflash'))
        # The least delay at the start and at the end: a frame read late (a loaded host) only
        # adds delay, so the least of many is the clocks' offset.
        offsets = [a - ((t.fw_time_us - frames[0][1].fw_time_us) & 0xFFFFFFFF) * 1e-6
                   for a, t in frames]
        part = max(1, len(offsets) // 4)
        drift = (min(offsets[-part:]) - min(offsets[:part])) / fw_span if fw_span > 0 else 0.0
        ratio = 1.0 - drift
        ok = abs(ratio - 1.0) <= CLOCK_TOLERANCE
        self.add(CheckResult('firmware clock', PASS if ok else WARN,
                             f'{ratio:.4f} x host clock', f'1 +-{CLOCK_TOLERANCE:.1%}',
                             '' if ok else 'CLOCK_DRIFT',
                             '' if ok else 'the firmware clock runs off: a board crystal '
                             'problem, or a host too loaded to read in time'))

    def check_at_rest(self, seconds: float = 0.5) -> None:
        """Bus voltage, joints near zero, current offsets and the driver fault line at rest."""
        frames = [t for _, t in self.link.samples(seconds)]
        if not frames:
            return
        robot, info = self.robot, self.info
        bus = statistics.median(t.bus_voltage for t in frames)
        low, full = robot.supply_low_voltage, robot.supply_full_voltage
        expected = f'{low:.1f}..{full:.1f} V'
        cutoff = robot.supply_cutoff_voltage
        if bus < 6.0 or any(t.flags & StatusFlag.LOW_VOLTAGE for t in frames):
            self.add(CheckResult('bus voltage', FAIL, f'{bus:.2f} V', expected, 'LOW_VOLTAGE',
                                 'the motors are not driven below 6 V: charge the battery, '
                                 'check the battery connector and fuse'))
        elif bus < cutoff or any(t.flags & StatusFlag.UNDERVOLTAGE for t in frames):
            self.add(CheckResult('bus voltage', FAIL, f'{bus:.2f} V', expected, 'UNDERVOLTAGE',
                                 f'below the battery cutoff {cutoff:.1f} V: the firmware keeps '
                                 'the motors off; charge the battery now (further discharge '
                                 'damages it)'))
        elif bus < low:
            self.add(CheckResult('bus voltage', FAIL, f'{bus:.2f} V', expected, 'BATTERY_LOW',
                                 'charge the battery'))
        elif bus > full + 0.3:
            self.add(CheckResult('bus voltage', WARN, f'{bus:.2f} V', expected, 'BATTERY_HIGH',
                                 'above a full 3S LiPo: is it the right battery? check the '
                                 '47k/10k divider'))
        else:
            self.add(CheckResult('bus voltage', PASS, f'{bus:.2f} V', expected))
        trip = robot.joint_limit + robot.joint_trip_margin
        for j in range(2):
            gamma = statistics.median(_gamma((t.count1, t.count2)[j], info) for t in frames)
            name = f'joint {j + 1} at start'
            expected = f'|gamma| <= {math.degrees(ZERO_ANGLE):.0f} deg'
            if abs(gamma) > trip:
                self.add(CheckResult(name, FAIL, _deg(gamma), expected, 'JOINT_LIMIT',
                                     f'beyond the trip at +-{math.degrees(trip):.0f} deg: the '
                                     'motors cannot be enabled; move it back by hand'))
            elif abs(gamma) > ZERO_ANGLE:
                self.add(CheckResult(name, FAIL, _deg(gamma), expected, 'NOT_STRAIGHT',
                                     'the counts are zeroed at power-up: switch the robot on '
                                     'with the body straight'))
            else:
                self.add(CheckResult(name, PASS, _deg(gamma), expected))
        rest = []
        flagged = any(t.flags & StatusFlag.CURRENT_OFFSET for t in frames)  # either sensor
        for j in range(2):
            offset = statistics.mean((t.current1, t.current2)[j] for t in frames)
            rest.append(offset)
            # The firmware's flag says one sensor is off; the readings say which.
            ok = abs(offset) <= CURRENT_OFFSET_MAX
            self.add(CheckResult(
                f'current {j + 1} at rest', PASS if ok else FAIL, f'{offset:+.3f} A',
                f'|i| <= {CURRENT_OFFSET_MAX} A', '' if ok else 'CURRENT_OFFSET',
                '' if ok else 'the sensor is not zeroed: power-cycle the board with the motors '
                'at rest (it zeroes at boot); check the sensor 5 V supply and divider'))
        if flagged and all(abs(i) <= CURRENT_OFFSET_MAX for i in rest):
            self.add(CheckResult(
                'current flag', FAIL, 'firmware flag CURRENT_OFFSET',
                'flag clear', 'CURRENT_OFFSET',
                'the firmware measured an offset that these samples do not show: power-cycle '
                'the board with the motors at rest and run again'))
        self._rest = (rest[0], rest[1])
        fault = any(t.flags & StatusFlag.OVERCURRENT for t in frames)
        self.add(CheckResult('driver fault line', FAIL if fault else PASS,
                             'nFAULT low' if fault else 'nFAULT high', 'nFAULT high',
                             'DRIVER_FAULT' if fault else '',
                             'a motor driver reports overcurrent, overtemperature or '
                             'undervoltage: check the motor leads for a short, the driver VIN, '
                             'pins 26/27' if fault else ''))

    def _enable(self, name: str) -> bool:
        reply = self.link.command(Enable())
        if isinstance(reply, Ack):
            return True
        if isinstance(reply, Nack):
            log = self._last_log()
            self.add(CheckResult(name, FAIL, f'ENABLE refused: {ErrorCode(reply.error).name}',
                                 'ENABLE acknowledged', self._trip_name(log),
                                 f'firmware says "{log}"' if log else 'see the checks above'))
        else:
            self.add(CheckResult(name, FAIL, 'no reply to ENABLE', 'ACK', 'NO_REPLY',
                                 'the firmware does not answer: reflash it'))
        return False

    def _last_log(self) -> str:
        self.link.pump(0.05)  # the LOG follows the NACK
        return self.link.logs[-1].text.decode(errors='replace') if self.link.logs else ''

    @staticmethod
    def _trip_name(log: str) -> str:
        if 'cutoff' in log:
            return 'UNDERVOLTAGE'
        if 'driver' in log:
            return 'DRIVER_FAULT'
        if 'joint' in log:
            return 'JOINT_LIMIT'
        return 'ENABLE_REFUSED'

    def check_watchdog(self) -> None:
        """Enable (zero gains), stop the heartbeats: the motors must go off after watchdog_ms."""
        link = self.link
        if not self._enable('watchdog'):
            return
        watchdog = self.robot.watchdog_timeout
        link.pump(0.05)
        link.heartbeats = False
        stopped = link.last_heartbeat
        n = len(link.telemetry)

        def tripped() -> bool:
            return any(t.flags & StatusFlag.WATCHDOG and not t.flags & StatusFlag.ENABLED
                       for _, t in link.telemetry[n:])

        ok = link.wait(tripped, watchdog + 1.0)
        link.heartbeats = True
        expected = f'{watchdog * 1e3:.0f} ms {WATCHDOG_SLACK[0] * 1e3:+.0f}/' \
            f'{WATCHDOG_SLACK[1] * 1e3:+.0f} ms'
        if not ok:
            self.add(CheckResult('watchdog', FAIL, f'no trip within {watchdog + 1:.2f} s',
                                 expected, 'WATCHDOG',
                                 'the motors stayed on without heartbeats: do not run the '
                                 'robot; reflash the firmware'))
            return
        arrival = next(a for a, t in link.telemetry[n:] if t.flags & StatusFlag.WATCHDOG)
        delay = arrival - stopped
        ok = WATCHDOG_SLACK[0] <= delay - watchdog <= WATCHDOG_SLACK[1]
        self.add(CheckResult('watchdog', PASS if ok else WARN, f'trip after {delay * 1e3:.0f} ms',
                             expected, '' if ok else 'WATCHDOG_LATE',
                             '' if ok else 'tripped, but not on time: check the CONFIG '
                             'watchdog_ms and the host load'))

    def check_estop(self) -> None:
        """ESTOP latches: motors off, a PULSE refused ESTOP_LATCHED, until the next ENABLE."""
        link = self.link
        if not self._enable('estop latch'):
            return
        reply = link.command(Estop())
        link.pump(0.2)
        t = link.latest()
        pulse = link.command(PulseCmd(1, **NUDGE))
        latched = (isinstance(reply, Ack) and t is not None and t.flags & StatusFlag.ESTOP
                   and not t.flags & StatusFlag.ENABLED and isinstance(pulse, Nack)
                   and pulse.error == ErrorCode.ESTOP_LATCHED)
        cleared = self._enable('estop latch')
        link.pump(0.05)
        t2 = link.latest()
        cleared = cleared and t2 is not None and not t2.flags & StatusFlag.ESTOP
        link.command(Disable())
        if reply is None or pulse is None:  # a reply lost on the wire proves nothing
            self.add(CheckResult('estop latch', FAIL, 'no reply to ESTOP or PULSE',
                                 'latched until ENABLE', 'NO_REPLY',
                                 'replies were lost: see the link check, then run again'))
            return
        ok = bool(latched and cleared)
        self.add(CheckResult('estop latch', PASS if ok else FAIL,
                             'latched, cleared by ENABLE' if ok else
                             f'latched {bool(latched)}, cleared {bool(cleared)}',
                             'latched until ENABLE', '' if ok else 'ESTOP',
                             '' if ok else 'ESTOP does not latch: do not run the robot; '
                             'reflash the firmware'))

    def _link_counts(self) -> tuple[int, int, int, int]:
        link, stats = self.link, self.link.session.stats
        return link.framing_errors, stats.seq_gaps, link.port_closes, stats.link_losses

    def check_link(self) -> None:
        """No frame lost, damaged or out of sequence, and the port never went away."""
        errors, gaps, closes, losses = (now - then for now, then in
                                        zip(self._link_counts(), self._baseline, strict=True))
        if closes or losses:
            self.add(CheckResult('link', FAIL, f'{closes} port losses, {losses} link losses',
                                 'none', 'LINK_LOST',
                                 'the USB link dropped: check the cable and connector, use a '
                                 'powered hub, keep the motor leads away from the USB cable'))
        elif errors or gaps:
            self.add(CheckResult('link', FAIL, f'{errors} bad frames, {gaps} missing',
                                 '0 bad, 0 missing', 'FRAME_ERRORS',
                                 'bytes lost or damaged: check the USB cable; is another '
                                 'program (ModemManager) writing to the port?'))
        else:
            self.add(CheckResult('link', PASS,
                                 f'{self.link.session.stats.packets} frames, 0 bad, 0 missing',
                                 '0 bad, 0 missing'))

    def check_hand(self, joint: int) -> None:
        """Move the joint by hand toward + (to its stop, 90 deg): the encoder's sign and scale."""
        link, info, j = self.link, self.info, joint - 1
        name = f'encoder {joint}'
        link.pump(0.05)
        if link.latest() is None:
            return
        self.hand.move(joint, math.degrees(HAND_ANGLE),
                       f'Motors are off. Move joint {joint} by hand toward + until its links '
                       'touch (90 deg), and hold it there')
        n = len(link.telemetry)

        def held(far: bool, since: int) -> bool:  # there and at rest: not passing through
            recent = [_gamma((t.count1, t.count2)[j], info) for _, t in
                      link.telemetry[max(since, len(link.telemetry) - HAND_SETTLE):]]
            there = (min(abs(g) for g in recent) > HAND_ANGLE / 2 if far else
                     max(abs(g) for g in recent) < ZERO_ANGLE) if recent else False
            return (len(recent) >= HAND_SETTLE and there
                    and max(recent) - min(recent) < HAND_SPREAD)

        ok = link.wait(lambda: held(True, n), HAND_TIMEOUT)
        t = link.latest()
        gamma = _gamma((t.count1, t.count2)[j], info)  # the zero is the power-up's: straight
        self.hand.release(joint)
        self.hand.move(joint, 0.0, f'Now put joint {joint} back straight and let go')
        back = len(link.telemetry)
        link.wait(lambda: held(False, back), HAND_TIMEOUT)
        self.hand.release(joint)
        expected = f'+{math.degrees(HAND_ANGLE):.0f} +-{math.degrees(HAND_TOLERANCE):.0f} deg'
        if not ok:
            self.add(CheckResult(name, FAIL, f'moved {_deg(gamma)}', expected, 'ENCODER_SILENT',
                                 f'the counts of joint {joint} do not follow the hand: check the '
                                 'encoder power (3.3 V) and its A/B wires'))
        elif gamma < 0:
            self._encoder_sign[j] = -1
            self.add(CheckResult(name, FAIL, f'moved {_deg(gamma)}', expected,
                                 'ENCODER_REVERSED',
                                 f'joint {joint} counts backwards: swap its encoder A/B wires '
                                 '(or flip kEncSign in the sketch)'))
        elif abs(gamma - HAND_ANGLE) > HAND_TOLERANCE:
            self.add(CheckResult(name, FAIL, f'moved {_deg(gamma)}', expected, 'ENCODER_SCALE',
                                 f'{info.counts_per_rev:.2f} counts/rev do not fit: check the '
                                 "encoder's CPR and the gear ratio in the robot file"))
        else:
            self.add(CheckResult(name, PASS, f'moved {_deg(gamma)}', expected))

    def check_motors(self) -> None:
        """Nudge both motors (a small pulse): each joint follows its duty, its current rises."""
        link = self.link
        link.command(Gains(self.robot.kp, self.robot.kd))  # the gains the robot runs with
        try:
            # Judged from the ENABLE on: a reversed joint a little off 0 runs away (and the
            # firmware trips RUNAWAY) as soon as the PD holds it, before the nudge starts.
            n = len(link.telemetry)
            if not self._enable('motor nudge'):
                return
            link.pump(0.05)
            link.command(PulseCmd(2, **NUDGE))
            link.pump(NUDGE_TIME)
            frames = [t for _, t in link.telemetry[n:]]
            self._judge_runaway(frames)
            if len(frames) >= 10 and self._judge_nudge(frames):  # sound: back to straight
                link.wait(lambda: link.latest().phase == Phase.DONE, 2.0)
                link.pump(0.3)
        finally:
            link.command(Disable())
            link.command(Gains(0.0, 0.0))

    def _judge_runaway(self, frames: list[Telemetry]) -> None:
        """Name the firmware's RUNAWAY trip of the nudge (protocol 3), with its LOG.

        A reversed encoder or motor turns the PD's feedback positive: the firmware stops the
        motors within tens of ms, before the joint reaches its stop. The per-motor verdicts
        below still tell an encoder from a motor (with the hand step's encoder sign).
        """
        if not any(t.flags & StatusFlag.RUNAWAY for t in frames):
            self.add(CheckResult('runaway trip', PASS, 'none', 'no RUNAWAY trip'))
            return
        log = next((m.text.decode(errors='replace') for m in reversed(self.link.logs)
                    if b'ran away' in m.text), 'RUNAWAY flag set')
        if log.startswith('joint ') and log[6:7] in ('1', '2'):
            self._runaway_joint = int(log[6])
        self.add(CheckResult('runaway trip', FAIL, log.split(':')[0], 'no RUNAWAY trip',
                             'RUNAWAY', f'firmware says "{log}": the PD pushed the joint away '
                             'from its setpoint; see the encoder and motor lines for which to '
                             'fix (swap the encoder A/B wires or the motor leads)'))

    def _judge_nudge(self, frames: list[Telemetry]) -> bool:
        """Add the verdicts of both motors; return True if both passed.

        The PD law assumes that + duty drives gamma_j up: the sum of duty * d(gamma) over the
        nudge (the work the drive did, in duty units) must be positive. It is judged per joint
        whichever way the joint went (the other joint's motion pushes it too), with the
        encoder's sign from the hand step; the current must rise with the duty.
        """
        info, sound = self.info, True
        for j in range(2):
            gamma = [_gamma((t.count1, t.count2)[j], info) * self._encoder_sign[j]
                     for t in frames]
            duty = [(t.duty1, t.duty2)[j] for t in frames]
            amps = [(t.current1, t.current2)[j] - self._rest[j] for t in frames]
            steps = [b - a for a, b in zip(gamma, gamma[1:], strict=False)]
            work = sum(d * s for d, s in zip(duty, steps, strict=False))
            path = sum(abs(s) for s in steps)
            scale = sum(abs(d * s) for d, s in zip(duty, steps, strict=False))
            agree = work / scale if scale > 0 else 0.0  # +1: always with its duty, -1: against
            along = sum(d * i for d, i in zip(duty, amps, strict=True))
            rise = max(abs(i) for i in amps)
            name = f'motor {j + 1}'
            expected = (f'+ duty moves it + (agreement >= {NUDGE_AGREE}), current rising with '
                        'the duty')
            measured = (f'moved {_deg(gamma[-1] - gamma[0])} (path {math.degrees(path):.1f} '
                        f'deg), with its duty {agree:+.2f}, current {rise:.3f} A')
            if path < NUDGE_MOVE:
                self.add(CheckResult(name, FAIL, measured, expected, 'MOTOR_SILENT',
                                     'the joint did not move: check the motor leads, the '
                                     'driver and its VIN'))
            elif agree <= -NUDGE_AGREE and self._runaway_joint not in (0, j + 1):
                # Braking against the other joint's runaway looks like turning against its
                # duty; that joint's verdict tells, this one cannot.
                self.add(CheckResult(name, WARN, measured, expected, 'MOTOR_UNCLEAR',
                                     f'joint {j + 1} was pushed about by joint '
                                     f'{self._runaway_joint} running away: fix that one and '
                                     'run again'))
                continue
            elif agree <= -NUDGE_AGREE:
                self.add(CheckResult(name, FAIL, measured, expected, 'MOTOR_REVERSED',
                                     f'joint {j + 1} turns against its duty: swap the motor '
                                     'leads (or flip kMotorSign in the sketch)'))
            elif agree < NUDGE_AGREE:
                self.add(CheckResult(name, WARN, measured, expected, 'MOTOR_UNCLEAR',
                                     f'joint {j + 1} was pushed about by the other joint: fix '
                                     'that one and run again'))
                continue
            elif rise < NUDGE_CURRENT or along <= 0:
                self.add(CheckResult(name, FAIL, measured, expected, 'CURRENT_SILENT',
                                     f'current {j + 1} does not rise with the duty: check the '
                                     'current sensor wiring (or its sign, kCurrentSign)'))
            else:
                self.add(CheckResult(name, PASS, measured, expected))
                continue
            sound = False
        return sound


def run_checks(port: str, *, min_build: int = 0, hand: Hand | None = None,
               motors: bool = False, echo: Callable[[str], None] = lambda _line: None,
               robot: Robot | None = None) -> Doctor:
    """Run the doctor on ``port``; return it (``results``, ``failed``, ``faults()``).

    :raises DoctorError: if the port cannot be used at all.
    """
    link = BoardLink(port)
    doctor = Doctor(link, robot or default_robot(), min_build, hand, motors, echo)
    link.open()
    try:
        doctor.run()
    finally:
        link.close()
    return doctor


def report_text(doctor: Doctor, port: str) -> str:
    """Return the report file's text: a header, then one line per check."""
    info = doctor.info
    head = [f'trident doctor report, {time.strftime("%Y-%m-%d %H:%M:%S")}', f'port: {port}',
            'firmware: ' + (f'protocol {info.protocol_version} build {info.firmware_build}'
                            if info else 'unknown')]
    lines = [r.line() for r in doctor.results]
    verdict = 'FAILED: ' + ', '.join(doctor.faults()) if doctor.failed else 'all checks passed'
    if doctor.faults(WARN):
        verdict += '; warnings: ' + ', '.join(doctor.faults(WARN))
    return '\n'.join(head + [''] + lines + ['', verdict]) + '\n'
