"""Protocol test vectors: generate ``docs/protocol_vectors.txt`` and parse it back.

The file format is specified in ``docs/protocol.md`` ("Test vectors"). Run
``python -m trident_driver.vectors PATH`` to rewrite the file; the package tests check that the
committed file equals what this module generates and that every line decodes.
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import astuple, dataclass, fields
import math
import pathlib
import struct
import sys

from trident_driver.framing import (
    MAX_PAYLOAD,
    Packet,
    cobs_encode,
    crc16,
    encode_frame,
    encode_packet,
)
from trident_driver.messages import (
    MESSAGES,
    AbortReason,
    Ack,
    Config,
    Disable,
    Enable,
    ErrorCode,
    Estop,
    FwHeartbeat,
    Gains,
    Heartbeat,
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
)

HALF_PI = math.pi / 2


class VectorFormatError(ValueError):
    """A line of the vectors file does not follow the documented format."""


def f32(value: float) -> float:
    """Return ``value`` rounded to IEEE-754 binary32, as the wire carries it."""
    return struct.unpack('<f', struct.pack('<f', value))[0]


def format_fields(message: Message) -> str:
    """Return ``field=value;...`` for ``message`` (floats as exact binary32, bytes as hex)."""
    parts = []
    for f, value in zip(fields(message), astuple(message), strict=True):
        if isinstance(value, bytes):
            text = value.hex()
        elif isinstance(value, float):
            text = repr(f32(value))
        else:
            text = str(int(value))
        parts.append(f'{f.name}={text}')
    return ';'.join(parts)


def parse_fields(cls: type[Message], text: str) -> Message:
    """Return the ``cls`` message described by ``field=value;...``.

    :raises VectorFormatError: on a missing, unknown or malformed field.
    """
    values: dict[str, str] = {}
    for item in filter(None, text.split(';')):
        name, sep, value = item.partition('=')
        if not sep:
            raise VectorFormatError(f'field {item!r} has no "="')
        values[name] = value
    kwargs: dict[str, object] = {}
    for f in fields(cls):
        if f.name not in values:
            raise VectorFormatError(f'{cls.__name__} field {f.name!r} missing')
        raw = values.pop(f.name)
        if f.type == 'bytes':
            kwargs[f.name] = bytes.fromhex(raw)
        elif f.type == 'float':
            kwargs[f.name] = float(raw)
        else:
            kwargs[f.name] = int(raw)
    if values:
        raise VectorFormatError(f'{cls.__name__} has no field(s) {sorted(values)}')
    return cls(**kwargs)


def _messages() -> list[tuple[str, Message, int]]:
    """Return (vector name, message, seq) for every message type and the edge cases."""
    telemetry = Telemetry(
        fw_time_us=123456789, count1=227, count2=-227, rate1=f32(4.5), rate2=f32(-4.5),
        current1=f32(0.75), current2=f32(-0.75), bus_voltage=f32(11.1), duty1=f32(0.5),
        duty2=f32(-0.5), pulse_id=7, phase=Phase.EXTENDING,
        flags=StatusFlag.ENABLED | StatusFlag.PULSE_ACTIVE | StatusFlag.HANDSHAKE, rx_errors=3)
    return [
        ('hello', Hello(protocol_version=2), 0),  # frozen with version 2, as all above 3
        ('hello_wrong_version', Hello(protocol_version=1), 1),
        ('heartbeat', Heartbeat(host_time_ms=1000), 2),
        ('heartbeat_seq_wrap', Heartbeat(host_time_ms=0xFFFFFFFF), 65535),
        ('enable', Enable(), 3),
        ('disable', Disable(), 4),
        ('estop', Estop(), 5),
        ('pulse_vertical_left', PulseCmd(pulse_id=1, gamma_max=f32(HALF_PI),
                                         omega_c=f32(math.radians(1000.0)),
                                         omega_e=f32(math.radians(900.0)), rest_time=0.25), 6),
        ('pulse_lateral_right', PulseCmd(pulse_id=0xDEADBEEF, gamma_max=f32(math.radians(50.0)),
                                         omega_c=f32(-math.radians(2000.0)),
                                         omega_e=f32(math.radians(900.0)), rest_time=0.0), 7),
        ('pulse_all_zero', PulseCmd(), 8),
        ('gains_default', Gains(kp=1.0, kd=f32(0.1)), 9),
        ('config_1khz', Config(telemetry_rate_hz=1000, watchdog_ms=250), 10),
        ('config_telemetry_off', Config(telemetry_rate_hz=0, watchdog_ms=2000), 11),
        ('telemetry', telemetry, 0),
        ('telemetry_all_zero', Telemetry(), 1),
        ('telemetry_extremes', Telemetry(
            fw_time_us=0xFFFFFFFF, count1=2**31 - 1, count2=-2**31, rate1=f32(-78.5),
            rate2=f32(78.5), current1=f32(-2.5), current2=f32(2.5), bus_voltage=f32(12.6),
            duty1=-1.0, duty2=1.0, pulse_id=0xFFFFFFFF, phase=Phase.ABORTED, flags=0xFFFF,
            rx_errors=0xFFFF), 65535),
        ('version', Version(protocol_version=2, firmware_build=20261213,
                            counts_per_rev=f32(909.72), joint_limit_lo=f32(-HALF_PI),
                            joint_limit_hi=f32(HALF_PI)), 0),
        ('fw_heartbeat', FwHeartbeat(fw_time_us=5000000,
                                     flags=StatusFlag.HANDSHAKE | StatusFlag.ESTOP), 2),
        ('ack_pulse', Ack(acked_type=MsgType.PULSE, acked_seq=6), 3),
        ('nack_not_enabled', Nack(nacked_type=MsgType.PULSE, nacked_seq=6,
                                  error=ErrorCode.NOT_ENABLED), 4),
        ('nack_version_mismatch', Nack(nacked_type=MsgType.HELLO, nacked_seq=1,
                                       error=ErrorCode.VERSION_MISMATCH), 5),
        ('pulse_event_compressing', PulseEvent(pulse_id=1, phase=Phase.COMPRESSING,
                                               reason=AbortReason.NONE, fw_time_us=1000), 6),
        ('pulse_event_aborted_watchdog', PulseEvent(pulse_id=1, phase=Phase.ABORTED,
                                                    reason=AbortReason.WATCHDOG,
                                                    fw_time_us=251000), 7),
        ('log_info', Log(level=LogLevel.INFO, text=b'trident fw ready'), 8),
        ('log_empty_text', Log(level=LogLevel.WARN, text=b''), 9),
        ('log_max_size', Log(level=LogLevel.ERROR,
                             text=bytes((i % 255) + 1 for i in range(Log.MAX_TEXT))), 10),
        ('log_max_size_zeros', Log(level=LogLevel.DEBUG, text=bytes(Log.MAX_TEXT)), 11),
        ('pulse_event_aborted_joint_limit', PulseEvent(pulse_id=2, phase=Phase.ABORTED,
                                                       reason=AbortReason.JOINT_LIMIT,
                                                       fw_time_us=2000), 12),
        # Protocol 3: its HELLO (a conformance run's first handshake) and its new codes.
        ('hello_v3', Hello(protocol_version=3), 0),
        ('pulse_event_aborted_runaway', PulseEvent(pulse_id=3, phase=Phase.ABORTED,
                                                   reason=AbortReason.RUNAWAY,
                                                   fw_time_us=3000), 13),
        ('pulse_event_aborted_undervoltage', PulseEvent(pulse_id=4, phase=Phase.ABORTED,
                                                        reason=AbortReason.UNDERVOLTAGE,
                                                        fw_time_us=4000), 14),
        ('fw_heartbeat_v3_flags', FwHeartbeat(
            fw_time_us=6000000, flags=StatusFlag.HANDSHAKE | StatusFlag.RUNAWAY
            | StatusFlag.UNDERVOLTAGE | StatusFlag.CURRENT_OFFSET), 15),
    ]


def _crc_lines() -> list[str]:
    cases = [b'123456789', b'', b'\x00', b'A', bytes(range(256))]
    return [f'crc|{data.hex()}|{crc16(data):04x}' for data in cases]


def _cobs_lines() -> list[str]:
    cases = [b'', b'\x00', b'\x00\x00', b'\x11\x22\x00\x33', b'\x11\x22\x33\x44',
             b'\x11\x00\x00\x00', bytes(range(1, 255)), bytes(range(0, 255)),
             bytes(range(1, 256)), bytes(range(2, 256)) + b'\x00',
             bytes(range(3, 256)) + b'\x00\x01', bytes(254) + b'\x01' * 254]
    return [f'cobs|{data.hex()}|{cobs_encode(data).hex()}' for data in cases]


def _bad_lines() -> list[str]:
    good = encode_packet(Packet(MsgType.ENABLE, 3))
    bad_crc = good[:-1] + bytes([good[-1] ^ 0x01])
    flipped_payload = encode_packet(Packet(MsgType.HEARTBEAT, 2, b'\xe8\x03\x00\x00'))
    flipped_payload = flipped_payload[:3] + b'\xe9' + flipped_payload[4:]
    too_long = bytes([1]) + b'\x00\x00' + bytes(MAX_PAYLOAD + 1)
    too_long += crc16(too_long).to_bytes(2, 'little')
    cases = [
        ('bad_crc_low_byte', cobs_encode(bad_crc) + b'\x00', 'crc'),
        ('bad_crc_payload_bit', cobs_encode(flipped_payload) + b'\x00', 'crc'),
        ('truncated_packet', cobs_encode(good[:3]) + b'\x00', 'length'),
        ('single_byte', b'\x01\x00', 'length'),
        ('cobs_block_overrun', b'\x05\x03\x00\x00', 'cobs'),
        ('packet_too_long', cobs_encode(too_long) + b'\x00', 'length'),
    ]
    return [f'bad|{name}|{frame.hex()}|{kind}' for name, frame, kind in cases]


def _stream_lines() -> list[str]:
    hb = Packet(MsgType.HEARTBEAT, 2, (1000).to_bytes(4, 'little'))
    en = Packet(MsgType.ENABLE, 3)
    hb_frame, en_frame = encode_frame(hb), encode_frame(en)
    garbage = bytes([0x55, 0xAA, 0x13, 0x37, 0xFF, 0x42])
    cases = [
        ('two_frames', hb_frame + en_frame, [hb, en], 0),
        ('leading_delimiters', b'\x00\x00' + hb_frame, [hb], 0),
        ('garbage_then_frame', garbage + b'\x00' + hb_frame, [hb], 1),
        ('garbage_glued_to_frame', garbage + hb_frame + en_frame, [en], 1),
        ('truncated_then_frame', hb_frame[:4] + b'\x00' + en_frame, [en], 1),
        ('crc_error_between', hb_frame + encode_frame(en)[:-2] + b'\x7e\x00' + hb_frame,
         [hb, hb], 1),
        ('overlong_then_frame', b'\x01' * 300 + b'\x00' + en_frame, [en], 1),
        ('partial_frame_at_end', hb_frame + en_frame[:-1], [hb], 0),
    ]
    lines = []
    for name, data, packets, errors in cases:
        listed = ','.join(encode_packet(p).hex() for p in packets) or '-'
        lines.append(f'stream|{name}|{data.hex()}|{listed}|{errors}')
    return lines


HEADER = """\
# Trident serial protocol test vectors, protocol version 2 and the records of 3 appended
# (docs/protocol.md, "Test vectors").
# Generated by `python -m trident_driver.vectors`; the layout of this file is frozen.
# One record per line, fields separated by '|'; lines starting with '#' and empty lines ignored.
#   crc|data_hex|crc16_hex                     CRC-16/CCITT-FALSE of data
#   cobs|raw_hex|encoded_hex                   canonical COBS, no delimiter
#   msg|name|type|seq|fields|packet_hex|frame_hex
#       type: 0x.. hex; seq: decimal; fields: name=value;... in wire order (ints decimal,
#       floats decimal and exactly representable in binary32, bytes as hex);
#       packet_hex: header+payload+CRC before COBS; frame_hex: COBS(packet) + 00 delimiter
#   bad|name|frame_hex|kind                    kind in {crc, cobs, length}: must be rejected
#   stream|name|input_hex|packets|errors       feed input to a deframer: the packet_hex list
#       (comma-separated, '-' for none) it must yield, and how many frames it must reject
"""


def generate() -> str:
    """Return the full text of the vectors file."""
    lines = [HEADER, '# CRC-16/CCITT-FALSE check values']
    lines += _crc_lines()
    lines += ['', '# COBS']
    lines += _cobs_lines()
    lines += ['', '# Messages: every type, sequence wrap, zeros for COBS, maximum size']
    for name, message, seq in _messages():
        packet = encode_packet(Packet(int(message.TYPE), seq, message.payload()))
        frame = cobs_encode(packet) + b'\x00'
        lines.append(f'msg|{name}|0x{int(message.TYPE):02x}|{seq}|{format_fields(message)}|'
                     f'{packet.hex()}|{frame.hex()}')
    lines += ['', '# Frames a receiver must reject']
    lines += _bad_lines()
    lines += ['', '# Byte streams for the deframer: resynchronisation']
    lines += _stream_lines()
    return '\n'.join(lines) + '\n'


@dataclass(frozen=True)
class Vector:
    """One parsed record: its kind and its '|'-separated columns after the kind."""

    kind: str
    columns: tuple[str, ...]


_COLUMNS = {'crc': 2, 'cobs': 2, 'msg': 6, 'bad': 3, 'stream': 4}


def parse(lines: Iterable[str]) -> list[Vector]:
    """Return the records of a vectors file.

    :raises VectorFormatError: on an unknown kind or a wrong column count.
    """
    out = []
    for number, line in enumerate(lines, 1):
        line = line.rstrip('\n')
        if not line.strip() or line.startswith('#'):
            continue
        kind, *columns = line.split('|')
        if _COLUMNS.get(kind) != len(columns):
            raise VectorFormatError(f'line {number}: {kind!r} with {len(columns)} columns')
        out.append(Vector(kind, tuple(columns)))
    return out


def message_class(type_text: str) -> type[Message]:
    """Return the message class of a ``0x..`` type column."""
    return MESSAGES[int(type_text, 16)]


def default_path() -> pathlib.Path:
    """Return the vectors file of the source tree (the repository's docs/)."""
    return pathlib.Path(__file__).resolve().parents[3] / 'docs' / 'protocol_vectors.txt'


def main(argv: list[str] | None = None) -> int:
    """Write the vectors file (to the path given, or to docs/ of the source tree)."""
    argv = sys.argv[1:] if argv is None else argv
    path = pathlib.Path(argv[0]) if argv else default_path()
    path.write_text(generate())
    print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
