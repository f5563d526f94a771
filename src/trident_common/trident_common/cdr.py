"""Hand-rolled CDR (little-endian, XCDR1) encoders for the two 1 kHz messages.

rclpy's Python -> C message conversion plus serialisation costs tens of microseconds per
message; at 1 kHz telemetry that is a large share of a core. Both backends (driver_node at
1 kHz, sim_node at 200-1000 Hz of simulated time) publish these pre-serialised bytes instead
(``Publisher.publish`` accepts ``bytes``). Pure: no rclpy; the tests check byte equality with
``rclpy.serialization.serialize_message``.
"""
from __future__ import annotations

from collections.abc import Sequence
import struct

_ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR_LE


class CdrWriter:
    """Append CDR primitives with alignment relative to the start of the payload."""

    def __init__(self) -> None:
        self.buf = bytearray(_ENCAPSULATION)

    def align(self, size: int) -> None:
        """Pad with zeros to a multiple of ``size`` (after the 4-byte encapsulation)."""
        self.buf += bytes(-(len(self.buf) - 4) % size)

    def pack(self, fmt: str, *values: object) -> None:
        """Append ``values`` packed by struct ``fmt`` (one primitive type), aligned."""
        self.align(struct.calcsize(fmt[-1]))
        self.buf += struct.pack('<' + fmt, *values)

    def string(self, text: str) -> None:
        """Append a CDR string (length with NUL, bytes, NUL)."""
        data = text.encode()
        self.pack('I', len(data) + 1)
        self.buf += data + b'\x00'

    def header(self, sec: int, nanosec: int, frame_id: str = '') -> None:
        """Append a std_msgs/Header."""
        self.pack('iI', sec, nanosec)
        self.string(frame_id)

    def doubles(self, values: Sequence[float], bounded: bool = False) -> None:
        """Append a float64 sequence (``bounded`` False) or a fixed array (True)."""
        if not bounded:
            self.pack('I', len(values))
        if values:
            self.pack(f'{len(values)}d', *values)


def joint_state(sec: int, nanosec: int, names: Sequence[str], position: Sequence[float],
                velocity: Sequence[float], effort: Sequence[float]) -> bytes:
    """Return the serialised sensor_msgs/JointState (frame_id empty)."""
    w = CdrWriter()
    w.header(sec, nanosec)
    w.pack('I', len(names))
    for name in names:
        w.string(name)
    for values in (position, velocity, effort):
        w.doubles(values)
    return bytes(w.buf)


class JointStateEncoder:
    """Fast :func:`joint_state` for two fixed names: only stamp and values are packed."""

    def __init__(self, names: Sequence[str]) -> None:
        if len(names) != 2:
            raise ValueError(f'JointStateEncoder is for 2 joints, got {len(names)}')
        # position doubles, velocity count + pad + doubles, effort count + pad + doubles
        self._tail = struct.Struct('<2dI4x2dI4x2d')
        reference = joint_state(1, 2, names, (3.0, 4.0), (5.0, 6.0), (7.0, 8.0))
        self._middle = reference[12:-self._tail.size]  # frame_id, names, position count
        if self.encode(1, 2, (3.0, 4.0), (5.0, 6.0), (7.0, 8.0)) != reference:
            raise ValueError(f'names {tuple(names)} break the cached 8-byte alignment')

    def encode(self, sec: int, nanosec: int, position: Sequence[float],
               velocity: Sequence[float], effort: Sequence[float]) -> bytes:
        """Return the same bytes as :func:`joint_state` for these values."""
        return (_ENCAPSULATION + struct.pack('<iI', sec, nanosec) + self._middle
                + self._tail.pack(position[0], position[1], 2, velocity[0], velocity[1], 2,
                                  effort[0], effort[1]))


def motor_state(sec: int, nanosec: int, current: Sequence[float], duty: Sequence[float],
                torque: Sequence[float], bus_voltage: float, enabled: bool,
                estop: bool) -> bytes:
    """Return the serialised trident_msgs/MotorState (frame_id empty)."""
    w = CdrWriter()
    w.header(sec, nanosec)
    for values in (current, duty, torque):
        w.doubles(values, bounded=True)
    w.pack('d', bus_voltage)
    w.pack('??', enabled, estop)
    return bytes(w.buf)


class MotorStateEncoder:
    """Fast :func:`motor_state`: the empty frame_id and the padding are cached."""

    def __init__(self) -> None:
        self._tail = struct.Struct('<7d??')
        reference = motor_state(1, 2, (3.0, 4.0), (5.0, 6.0), (7.0, 8.0), 9.0, True, False)
        self._middle = reference[12:-self._tail.size]  # frame_id and the doubles' alignment
        if self.encode(1, 2, (3.0, 4.0), (5.0, 6.0), (7.0, 8.0), 9.0, True, False) != reference:
            raise ValueError('MotorStateEncoder does not reproduce motor_state')

    def encode(self, sec: int, nanosec: int, current: Sequence[float], duty: Sequence[float],
               torque: Sequence[float], bus_voltage: float, enabled: bool,
               estop: bool) -> bytes:
        """Return the same bytes as :func:`motor_state` for these values."""
        return (_ENCAPSULATION + struct.pack('<iI', sec, nanosec) + self._middle
                + self._tail.pack(current[0], current[1], duty[0], duty[1], torque[0],
                                  torque[1], bus_voltage, enabled, estop))
