"""The firmware side of the protocol, as the Teensy runs it, over the trident_sim plant.

Pure: :class:`Firmware` takes packets and 1 kHz ticks and returns the frames to send. The
emulator (``emulator.py``) wraps it with a pty and a real-time loop. Behaviour follows
``docs/protocol.md`` section 3.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import math

from trident_common.pulse import JOINT_LIMIT, MAX_REST_TIME, Pulse, PulseLimits
from trident_common.robot import default_robot
from trident_driver.framing import Packet
from trident_driver.messages import (
    DEFAULT_WATCHDOG_MS,
    PROTOCOL_VERSION,
    AbortReason,
    Ack,
    Config,
    DecodeError,
    Enable,
    ErrorCode,
    FwHeartbeat,
    Gains,
    Hello,
    Log,
    LogLevel,
    Message,
    MsgType,
    Nack,
    Phase,
    PulseCmd,
    PulseEvent,
    StatusFlag,
    Telemetry,
    Version,
    decode,
    encode,
)
from trident_sim.controller import Phase as SimPhase
from trident_sim.controller import PulseCommand, pd_pair
from trident_sim.params import RobotParams
from trident_sim.plant import HybridPlant, PlantState, SimulationError

TICK = 1e-3  # [s], the Teensy's 1 kHz control loop
COUNTS_PER_REV = default_robot().counts_per_joint_rev  # encoder CPR x gear ratio (robot file)
DEFAULT_TELEMETRY_HZ = 200  # [Hz], protocol.md
HEARTBEAT_TICKS = 100  # FW_HEARTBEAT every 100 ms
BATTERY_RESISTANCE = 0.05  # [ohm], 3S LiPo internal resistance, makes the bus voltage sag
MAX_KP, MAX_KD = 20.0, 2.0  # gain ranges the firmware accepts, protocol.md
_SIM_PHASE = {SimPhase.COMPRESSING: Phase.COMPRESSING, SimPhase.EXTENDING: Phase.EXTENDING,
              SimPhase.RESTING: Phase.RESTING, SimPhase.DONE: Phase.DONE}


@dataclass(frozen=True)
class FirmwareSpec:
    """Identity of the emulated firmware (what VERSION reports)."""

    protocol_version: int = PROTOCOL_VERSION
    firmware_build: int = 1
    counts_per_rev: float = COUNTS_PER_REV
    joint_limit: float = JOINT_LIMIT  # [rad]
    max_telemetry_hz: int = 1000  # [Hz]


class Firmware:
    """Firmware state machine: session, watchdog, pulse generator, PD loop, telemetry."""

    def __init__(self, params: RobotParams, spec: FirmwareSpec = FirmwareSpec(),
                 plant: HybridPlant | None = None) -> None:
        self.params = params
        self.spec = spec
        self.plant = plant if plant is not None else HybridPlant(params)
        self.limits = PulseLimits(gamma_max=spec.joint_limit)
        self.ticks = 0
        self.session = False
        self.enabled = False
        self.estop = False
        self.watchdog_tripped = False
        self.telemetry_hz = DEFAULT_TELEMETRY_HZ
        self.watchdog_ms = DEFAULT_WATCHDOG_MS
        self.rx_errors = 0
        self.pulse_id = 0
        self.phase = Phase.IDLE
        self.tau = (0.0, 0.0)
        self._command: PulseCommand | None = None
        self._pulse_t0 = 0
        self._last_rx_tick = 0
        self._acc = 0
        self._seq = 0
        self._out: list[bytes] = []

    @property
    def time_us(self) -> int:
        """Return the firmware clock [us] mod 2^32."""
        return (self.ticks * 1000) & 0xFFFFFFFF

    def take_output(self) -> list[bytes]:
        """Return and clear the frames produced since the last call."""
        out, self._out = self._out, []
        return out

    def _send(self, message: Message) -> None:
        self._out.append(encode(message, self._seq))
        self._seq = (self._seq + 1) & 0xFFFF

    def log(self, level: LogLevel, text: str) -> None:
        """Queue a LOG message."""
        self._send(Log(level, text.encode()))

    def rx_error(self) -> None:
        """Count a host frame that failed COBS, CRC or length checks."""
        self.rx_errors = (self.rx_errors + 1) & 0xFFFF

    # Host packets

    def receive(self, packet: Packet) -> None:
        """Handle one valid host packet (protocol.md section 3, 'Commands')."""
        self._last_rx_tick = self.ticks
        try:
            message = decode(packet)
        except DecodeError as err:
            self._send(Nack(packet.msg_type, packet.seq, err.code))
            return
        if isinstance(message, Hello):
            self._hello(message, packet.seq)
            return
        kind = MsgType(packet.msg_type)
        if kind is MsgType.HEARTBEAT:
            return
        if kind is MsgType.ESTOP:
            self._stop(AbortReason.ESTOP)
            self.estop = True
            self._send(Ack(kind, packet.seq))
            return
        if kind is MsgType.DISABLE:
            self._stop(AbortReason.DISABLED)
            self._send(Ack(kind, packet.seq))
            return
        if kind >= MsgType.TELEMETRY:  # firmware-to-host types make no sense here
            self._send(Nack(kind, packet.seq, ErrorCode.UNKNOWN_TYPE))
            return
        if not self.session:
            self._send(Nack(kind, packet.seq, ErrorCode.NO_HANDSHAKE))
            return
        error = self._command_error(message)
        if error is not None:
            self._send(Nack(kind, packet.seq, error))
            return
        self._send(Ack(kind, packet.seq))
        self._apply(message)

    def _hello(self, hello: Hello, seq: int) -> None:
        self._send(Version(self.spec.protocol_version, self.spec.firmware_build,
                           self.spec.counts_per_rev, -self.spec.joint_limit,
                           self.spec.joint_limit, self.spec.max_telemetry_hz))
        self._stop(AbortReason.HELLO)
        if hello.protocol_version != self.spec.protocol_version:
            self.session = False
            self._send(Nack(MsgType.HELLO, seq, ErrorCode.VERSION_MISMATCH))
            self.log(LogLevel.ERROR, f'host speaks protocol {hello.protocol_version}, '
                                     f'firmware {self.spec.protocol_version}')
            return
        self.session = True
        self.telemetry_hz, self.watchdog_ms, self._acc = (
            DEFAULT_TELEMETRY_HZ, DEFAULT_WATCHDOG_MS, 0)

    def _command_error(self, message: Message) -> ErrorCode | None:
        if isinstance(message, PulseCmd):
            if self.estop:
                return ErrorCode.ESTOP_LATCHED
            if not self.enabled:
                return ErrorCode.NOT_ENABLED
            if not self._pulse_ok(message):
                return ErrorCode.BAD_VALUE
            if self.phase in (Phase.COMPRESSING, Phase.EXTENDING, Phase.RESTING):
                return ErrorCode.BUSY
        elif isinstance(message, Gains):
            if not (0.0 <= message.kp <= MAX_KP and 0.0 <= message.kd <= MAX_KD):
                return ErrorCode.BAD_VALUE  # NaN fails both comparisons
        elif isinstance(message, Config):
            if not (0 <= message.telemetry_rate_hz <= self.spec.max_telemetry_hz
                    and 50 <= message.watchdog_ms <= 2000):
                return ErrorCode.BAD_VALUE
        return None

    def _pulse_ok(self, cmd: PulseCmd) -> bool:
        values = (cmd.gamma_max, cmd.omega_c, cmd.omega_e, cmd.rest_time)
        if not all(math.isfinite(v) for v in values):
            return False
        w = self.limits.omega_max
        return (0.0 < cmd.gamma_max <= self.limits.gamma_max + 1e-6 and cmd.omega_c != 0.0
                and abs(cmd.omega_c) <= w + 1e-4 and 0.0 < cmd.omega_e <= w + 1e-4
                and 0.0 <= cmd.rest_time <= MAX_REST_TIME)

    def _apply(self, message: Message) -> None:
        if isinstance(message, Enable):
            self.enabled, self.estop, self.watchdog_tripped = True, False, False
        elif isinstance(message, Gains):
            self.params = replace(self.params, kp=message.kp, kd=message.kd)
        elif isinstance(message, Config):
            self.telemetry_hz, self.watchdog_ms = message.telemetry_rate_hz, message.watchdog_ms
        elif isinstance(message, PulseCmd):
            self._command = PulseCommand(Pulse(message.gamma_max, message.omega_c,
                                               message.omega_e, message.rest_time,
                                               message.pulse_id))
            self.pulse_id, self._pulse_t0 = message.pulse_id, self.ticks + 1
            self._set_phase(Phase.COMPRESSING)

    def _set_phase(self, phase: Phase, reason: AbortReason = AbortReason.NONE) -> None:
        self.phase = phase
        self._send(PulseEvent(self.pulse_id, phase, reason, self.time_us))

    def _stop(self, reason: AbortReason) -> None:
        """Motors off; abort a running pulse with ``reason``."""
        self.enabled = False
        if self._command is not None:
            self._command = None
            self._set_phase(Phase.ABORTED, reason)

    # The 1 kHz loop

    def tick(self) -> None:
        """Run one control period: watchdog, pulse generator, PD, plant, telemetry."""
        self.ticks += 1
        if (self.session and self.enabled
                and (self.ticks - self._last_rx_tick) > self.watchdog_ms):
            self.watchdog_tripped = True
            self._stop(AbortReason.WATCHDOG)
            self.log(LogLevel.WARN, f'watchdog: no host frame for {self.watchdog_ms} ms, '
                                    'motors disabled')
        gamma_c, omega_cmd = self._command_sample()
        g1, g2, gd1, gd2 = self.plant.joint_readings()
        if self.enabled:
            self.tau = pd_pair(gamma_c, omega_cmd, g1, g2, gd1, gd2, self.params)
        else:
            self.tau = (0.0, 0.0)
        try:
            self.plant.step(TICK, self.tau)
        except SimulationError as err:
            self._stop(AbortReason.DISABLED)
            self.log(LogLevel.ERROR, f'plant: {err}; motors disabled, plant reset')
            self.plant.set_state(PlantState())
        if not self.session:
            return
        self._acc += self.telemetry_hz
        if self._acc >= 1000:
            self._acc -= 1000
            self._send(self.telemetry())
        if self.ticks % HEARTBEAT_TICKS == 0:
            self._send(FwHeartbeat(self.time_us, self.flags()))

    def _command_sample(self) -> tuple[float, float]:
        if self._command is None or self.ticks < self._pulse_t0:
            return 0.0, 0.0
        gamma_c, omega_cmd, sim_phase = self._command.sample((self.ticks - self._pulse_t0) * TICK)
        phase = _SIM_PHASE[sim_phase]
        while phase > self.phase:  # report every phase entered, a zero-length rest included
            self._set_phase(Phase(self.phase + 1))
        if phase is Phase.DONE:
            self._command = None
        return gamma_c, omega_cmd

    def flags(self) -> int:
        """Return the StatusFlag word."""
        g1, g2, _, _ = self.plant.joint_readings()
        flags = StatusFlag(0)
        for bit, on in ((StatusFlag.ENABLED, self.enabled), (StatusFlag.ESTOP, self.estop),
                        (StatusFlag.WATCHDOG, self.watchdog_tripped),
                        (StatusFlag.PULSE_ACTIVE, self._command is not None),
                        (StatusFlag.HANDSHAKE, self.session),
                        (StatusFlag.JOINT_LIMIT, max(abs(g1), abs(g2)) > self.spec.joint_limit)):
            if on:
                flags |= bit
        return int(flags)

    def telemetry(self) -> Telemetry:
        """Return the TELEMETRY sample of the current tick."""
        p = self.params
        g1, g2, gd1, gd2 = self.plant.joint_readings()
        scale = self.spec.counts_per_rev / (2.0 * math.pi)
        i1, i2 = self.tau[0] / p.k_t, self.tau[1] / p.k_t  # joint-side torque constant
        bus = p.v_supply - BATTERY_RESISTANCE * (abs(i1) + abs(i2))
        return Telemetry(self.time_us, round(g1 * scale), round(g2 * scale), gd1, gd2, i1, i2,
                         bus, self._duty(self.tau[0], gd1), self._duty(self.tau[1], gd2),
                         self.pulse_id & 0xFFFFFFFF, int(self.phase), self.flags(),
                         self.rx_errors)

    def _duty(self, tau: float, rate: float) -> float:
        """Return the PWM duty that gives ``tau`` at ``rate`` on the linear motor model."""
        p = self.params
        duty = (tau + p.tau_stall / p.omega_nl * rate) / (p.v_ratio * p.tau_stall)
        return max(-1.0, min(1.0, duty)) if self.enabled else 0.0
