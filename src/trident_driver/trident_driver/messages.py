"""Message types and their fixed little-endian payload layouts (``docs/protocol.md``).

Pure Python: a message is a frozen dataclass; :func:`encode` turns it into a wire frame and
:func:`decode` turns a :class:`~trident_driver.framing.Packet` back into a message.
"""
from __future__ import annotations

from dataclasses import astuple, dataclass, fields
import enum
import functools
import struct
from typing import ClassVar

from trident_common.robot import default_robot
from trident_driver.framing import MAX_PAYLOAD, Packet, encode_frame

_ROBOT = default_robot()
DEFAULT_WATCHDOG_MS = round(_ROBOT.watchdog_timeout * 1e3)  # [ms], the robot file's

PROTOCOL_VERSION = 3  # bump on any change of a layout or of a meaning in docs/protocol.md
MAX_KP, MAX_KD = 20.0, 2.0  # GAINS ranges the firmware accepts [N*m/rad], [N*m*s/rad]


class MsgType(enum.IntEnum):
    """Message-type byte; host -> firmware below 0x80, firmware -> host from 0x80."""

    HELLO = 0x01
    HEARTBEAT = 0x02
    ENABLE = 0x03
    DISABLE = 0x04
    ESTOP = 0x05
    PULSE = 0x06
    GAINS = 0x07
    CONFIG = 0x08
    TELEMETRY = 0x80
    VERSION = 0x81
    FW_HEARTBEAT = 0x82
    ACK = 0x83
    NACK = 0x84
    PULSE_EVENT = 0x85
    LOG = 0x86


class Phase(enum.IntEnum):
    """Pulse phase; values 1..5 equal trident_msgs/PulseStatus constants."""

    IDLE = 0
    COMPRESSING = 1
    EXTENDING = 2
    RESTING = 3
    DONE = 4
    ABORTED = 5


class AbortReason(enum.IntEnum):
    """Why the firmware aborted a pulse (PULSE_EVENT.reason)."""

    NONE = 0
    ESTOP = 1
    DISABLED = 2
    WATCHDOG = 3
    HELLO = 4
    JOINT_LIMIT = 5  # protocol 2: a joint left its limit
    DRIVER_FAULT = 6  # protocol 2: a motor driver reported a fault
    RUNAWAY = 7  # protocol 3: a joint ran away from its setpoint against the PD
    UNDERVOLTAGE = 8  # protocol 3: the bus stayed below the battery's cutoff


class ErrorCode(enum.IntEnum):
    """NACK error codes."""

    UNKNOWN_TYPE = 1
    BAD_LENGTH = 2
    BAD_VALUE = 3
    NOT_ENABLED = 4
    BUSY = 5
    ESTOP_LATCHED = 6
    NO_HANDSHAKE = 7
    VERSION_MISMATCH = 8


class StatusFlag(enum.IntFlag):
    """Bits of the firmware status word (TELEMETRY.flags, FW_HEARTBEAT.flags)."""

    ENABLED = 1 << 0
    ESTOP = 1 << 1
    WATCHDOG = 1 << 2
    PULSE_ACTIVE = 1 << 3
    HANDSHAKE = 1 << 4
    OVERCURRENT = 1 << 5
    JOINT_LIMIT = 1 << 6
    LOW_VOLTAGE = 1 << 7
    RUNAWAY = 1 << 8  # protocol 3: tripped since the last ENABLE
    UNDERVOLTAGE = 1 << 9  # protocol 3: filtered bus below the cutoff
    CURRENT_OFFSET = 1 << 10  # protocol 3: a current reads off zero with the motors off


class LogLevel(enum.IntEnum):
    """LOG severity."""

    DEBUG = 0
    INFO = 1
    WARN = 2
    ERROR = 3


class DecodeError(ValueError):
    """A valid packet whose type is unknown or whose payload does not fit its layout."""

    def __init__(self, message: str, code: ErrorCode) -> None:
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class Message:
    """Base of every message: ``TYPE`` is its type byte, ``LAYOUT`` its struct format."""

    TYPE: ClassVar[MsgType]
    LAYOUT: ClassVar[str] = '<'

    def payload(self) -> bytes:
        """Return the little-endian payload bytes."""
        return struct.pack(self.LAYOUT, *astuple(self))

    @classmethod
    def from_payload(cls, payload: bytes) -> Message:
        """Return the message whose payload is ``payload``.

        :raises DecodeError: if the length does not match the layout.
        """
        layout, names = _codec(cls)
        if len(payload) != layout.size:
            raise DecodeError(f'{cls.TYPE.name} payload is {len(payload)} bytes, expected '
                              f'{layout.size}', ErrorCode.BAD_LENGTH)
        # A frozen dataclass's __init__ sets each field through object.__setattr__, 15 calls
        # for a TELEMETRY at 1 kHz; one dict update builds the same instance (no message has
        # a __post_init__) in half the time.
        message = object.__new__(cls)
        message.__dict__.update(zip(names, layout.unpack(payload), strict=True))
        return message


@functools.cache
def _codec(cls: type[Message]) -> tuple[struct.Struct, tuple[str, ...]]:
    """Return the compiled payload layout of ``cls`` and its field names in wire order."""
    return struct.Struct(cls.LAYOUT), field_names(cls)


# Host -> firmware


@dataclass(frozen=True)
class Hello(Message):
    """Start (or restart) a session; answered by VERSION."""

    TYPE = MsgType.HELLO
    LAYOUT = '<H'
    protocol_version: int = PROTOCOL_VERSION


@dataclass(frozen=True)
class Heartbeat(Message):
    """Host liveness; the firmware disables the motors when none arrives within the watchdog."""

    TYPE = MsgType.HEARTBEAT
    LAYOUT = '<I'
    host_time_ms: int = 0  # [ms], host monotonic clock mod 2^32, informational


@dataclass(frozen=True)
class Enable(Message):
    """Enable the motors and clear a latched estop."""

    TYPE = MsgType.ENABLE


@dataclass(frozen=True)
class Disable(Message):
    """Disable the motors (duty 0), aborting a running pulse."""

    TYPE = MsgType.DISABLE


@dataclass(frozen=True)
class Estop(Message):
    """Latch the emergency stop: motors off, pulse aborted, until the next ENABLE."""

    TYPE = MsgType.ESTOP


@dataclass(frozen=True)
class PulseCmd(Message):
    """Run one triangular pulse (docs/model.md#command), SI units, IEEE-754 binary32."""

    TYPE = MsgType.PULSE
    LAYOUT = '<Iffff'
    pulse_id: int = 0
    gamma_max: float = 0.0  # [rad]
    omega_c: float = 0.0  # [rad/s], signed
    omega_e: float = 0.0  # [rad/s], > 0
    rest_time: float = 0.0  # [s]


@dataclass(frozen=True)
class Gains(Message):
    """Set the PD gains of both joints."""

    TYPE = MsgType.GAINS
    LAYOUT = '<ff'
    kp: float = _ROBOT.kp  # [N*m/rad]
    kd: float = _ROBOT.kd  # [N*m*s/rad]


@dataclass(frozen=True)
class Config(Message):
    """Set the telemetry rate (0 = off) and the heartbeat watchdog."""

    TYPE = MsgType.CONFIG
    LAYOUT = '<HH'
    telemetry_rate_hz: int = 200  # [Hz], 0..1000
    watchdog_ms: int = DEFAULT_WATCHDOG_MS  # [ms], 50..2000


# Firmware -> host


@dataclass(frozen=True)
class Telemetry(Message):
    """One sample of the 1 kHz loop; joint 1 is index 1, joint 2 index 2."""

    TYPE = MsgType.TELEMETRY
    LAYOUT = '<Iii' + 'f' * 7 + 'IBHH'
    fw_time_us: int = 0  # [us], firmware clock mod 2^32
    count1: int = 0  # encoder counts, 0 = straight joint
    count2: int = 0
    rate1: float = 0.0  # [rad/s], filtered joint rate
    rate2: float = 0.0
    current1: float = 0.0  # [A], signed with the drive direction
    current2: float = 0.0
    bus_voltage: float = 0.0  # [V]
    duty1: float = 0.0  # [-1, 1]
    duty2: float = 0.0
    pulse_id: int = 0  # id of the running (or last) pulse
    phase: int = Phase.IDLE
    flags: int = 0  # StatusFlag bits
    rx_errors: int = 0  # host frames the firmware rejected, mod 2^16


@dataclass(frozen=True)
class Version(Message):
    """Answer to HELLO: what the firmware speaks and how the robot is built."""

    TYPE = MsgType.VERSION
    LAYOUT = '<HIfffH'
    protocol_version: int = PROTOCOL_VERSION
    firmware_build: int = 0
    counts_per_rev: float = _ROBOT.counts_per_joint_rev  # encoder counts per joint revolution
    joint_limit_lo: float = -_ROBOT.joint_limit  # [rad]
    joint_limit_hi: float = _ROBOT.joint_limit  # [rad]
    max_telemetry_hz: int = 1000  # [Hz]


@dataclass(frozen=True)
class FwHeartbeat(Message):
    """Firmware liveness at 10 Hz, whatever the telemetry rate."""

    TYPE = MsgType.FW_HEARTBEAT
    LAYOUT = '<IH'
    fw_time_us: int = 0  # [us]
    flags: int = 0  # StatusFlag bits


@dataclass(frozen=True)
class Ack(Message):
    """A host command was accepted."""

    TYPE = MsgType.ACK
    LAYOUT = '<BH'
    acked_type: int = 0
    acked_seq: int = 0


@dataclass(frozen=True)
class Nack(Message):
    """A host command was refused, with an :class:`ErrorCode`."""

    TYPE = MsgType.NACK
    LAYOUT = '<BHB'
    nacked_type: int = 0
    nacked_seq: int = 0
    error: int = 0


@dataclass(frozen=True)
class PulseEvent(Message):
    """A pulse changed phase (sent once per change, independent of telemetry)."""

    TYPE = MsgType.PULSE_EVENT
    LAYOUT = '<IBBI'
    pulse_id: int = 0
    phase: int = Phase.IDLE
    reason: int = AbortReason.NONE
    fw_time_us: int = 0  # [us]


@dataclass(frozen=True)
class Log(Message):
    """Free text from the firmware: level byte, then UTF-8 text filling the payload."""

    TYPE = MsgType.LOG
    MAX_TEXT: ClassVar[int] = MAX_PAYLOAD - 1
    level: int = LogLevel.INFO
    text: bytes = b''

    def payload(self) -> bytes:
        """Return level byte + text (truncated to :attr:`MAX_TEXT` bytes)."""
        return bytes([self.level]) + bytes(self.text[:self.MAX_TEXT])

    @classmethod
    def from_payload(cls, payload: bytes) -> Log:
        """Return the LOG message of ``payload``.

        :raises DecodeError: if the payload is empty (no level byte).
        """
        if not payload:
            raise DecodeError('LOG payload is empty, expected at least the level byte',
                              ErrorCode.BAD_LENGTH)
        return cls(payload[0], bytes(payload[1:]))


MESSAGES: dict[int, type[Message]] = {
    cls.TYPE: cls for cls in (Hello, Heartbeat, Enable, Disable, Estop, PulseCmd, Gains, Config,
                              Telemetry, Version, FwHeartbeat, Ack, Nack, PulseEvent, Log)}


def encode(message: Message, seq: int) -> bytes:
    """Return the wire frame (COBS + 0x00) of ``message`` sent with sequence number ``seq``."""
    return encode_frame(Packet(int(message.TYPE), seq, message.payload()))


def decode(packet: Packet) -> Message:
    """Return the message carried by ``packet``.

    :raises DecodeError: on an unknown type or a payload of the wrong length.
    """
    cls = MESSAGES.get(packet.msg_type)
    if cls is None:
        raise DecodeError(f'unknown message type 0x{packet.msg_type:02X}',
                          ErrorCode.UNKNOWN_TYPE)
    return cls.from_payload(packet.payload)


def field_names(cls: type[Message]) -> tuple[str, ...]:
    """Return the payload field names of ``cls`` in wire order."""
    return tuple(f.name for f in fields(cls))
