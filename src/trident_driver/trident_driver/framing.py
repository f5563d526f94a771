"""Wire framing of the Trident serial protocol: CRC-16, COBS, packets and a streaming deframer.

No I/O; COBS is the ``cobs`` package's C code. The byte-level specification is
``docs/protocol.md``.
"""
from __future__ import annotations

import binascii
from dataclasses import dataclass, field
import struct
from typing import NamedTuple

from cobs import cobs as _cobs

HEADER_SIZE = 3  # msg_type u8 + seq u16
CRC_SIZE = 2
MAX_PAYLOAD = 240  # [bytes], bounds the LOG text and every buffer on the Teensy
MIN_PACKET = HEADER_SIZE + CRC_SIZE
MAX_PACKET = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE
# COBS adds one code byte per started 254-byte block; 245 bytes fit in one block plus one.
MAX_ENCODED = MAX_PACKET + 1 + MAX_PACKET // 254
MAX_FRAME = MAX_ENCODED + 1  # with the 0x00 delimiter
SEQ_MODULO = 1 << 16

_HEADER = struct.Struct('<BH')
_OVERLONG = f'frame longer than {MAX_ENCODED} bytes without a delimiter'
_CRC = struct.Struct('<H')


class FrameError(ValueError):
    """A frame could not be turned into a packet (bad COBS, CRC, or length)."""


class CrcError(FrameError):
    """The CRC-16 carried by a packet does not match its contents."""


class CobsError(FrameError):
    """A frame is not valid COBS."""


class LengthError(FrameError):
    """A packet is shorter than a header plus CRC, or longer than the maximum."""


def crc16(data: bytes, init: int = 0xFFFF) -> int:
    """Return the CRC-16/CCITT-FALSE of ``data`` (poly 0x1021, init 0xFFFF, no reflection).

    ``binascii.crc_hqx`` is exactly this CRC when started from 0xFFFF; check value
    ``crc16(b'123456789') == 0x29B1``.
    """
    return binascii.crc_hqx(data, init)


def cobs_encode(data: bytes) -> bytes:
    """Return the canonical COBS encoding of ``data`` (no delimiter appended).

    A run of 254 non-zero bytes is a 0xFF block with no implied zero; a final 0xFF block is not
    followed by an empty 0x01 block (the form of Cheshire and Baker, 1999, which the ``cobs``
    package implements).
    """
    return _cobs.encode(data)


def cobs_decode(data: bytes) -> bytes:
    """Return the bytes that ``data`` (one COBS frame without delimiter) encodes.

    The ``cobs`` package's C decoder, about 20 times faster on telemetry than a pure-Python
    loop (bench/bench_framing.py); the driver decodes every frame of a 1 kHz stream.

    :raises CobsError: on an empty frame, a zero byte or a block running past the end.
    """
    if not data:
        raise CobsError('empty COBS frame')
    try:
        return _cobs.decode(data)
    except _cobs.DecodeError as err:
        raise CobsError(f'invalid COBS frame of {len(data)} bytes: {err}') from None


class Packet(NamedTuple):
    """One packet: message type, sender sequence number and payload (CRC not included).

    A named tuple, not a dataclass: one is built per frame at 1 kHz, and a tuple builds in a
    quarter of the time.
    """

    msg_type: int
    seq: int
    payload: bytes = b''


def encode_packet(packet: Packet) -> bytes:
    """Return header + payload + little-endian CRC-16 of ``packet`` (before COBS).

    :raises LengthError: if the payload exceeds :data:`MAX_PAYLOAD`.
    """
    if len(packet.payload) > MAX_PAYLOAD:
        raise LengthError(f'payload of {len(packet.payload)} bytes exceeds {MAX_PAYLOAD}')
    body = _HEADER.pack(packet.msg_type, packet.seq % SEQ_MODULO) + bytes(packet.payload)
    return body + _CRC.pack(crc16(body))


def decode_packet(raw: bytes) -> Packet:
    """Return the packet in ``raw`` (COBS-decoded bytes), checking its length and CRC.

    :raises LengthError: if ``raw`` is shorter than a header plus CRC or too long.
    :raises CrcError: if the CRC does not match.
    """
    if len(raw) < MIN_PACKET:
        raise LengthError(f'packet of {len(raw)} bytes is shorter than the minimum {MIN_PACKET}')
    if len(raw) > MAX_PACKET:
        raise LengthError(f'packet of {len(raw)} bytes exceeds the maximum {MAX_PACKET}')
    (sent,) = _CRC.unpack_from(raw, len(raw) - CRC_SIZE)
    computed = crc16(raw[:-CRC_SIZE])
    if computed != sent:
        raise CrcError(f'CRC mismatch: packet carries 0x{sent:04X}, computed 0x{computed:04X}')
    msg_type, seq = _HEADER.unpack_from(raw)
    return Packet(msg_type, seq, bytes(raw[HEADER_SIZE:-CRC_SIZE]))


def encode_frame(packet: Packet) -> bytes:
    """Return the bytes sent on the wire for ``packet``: COBS(packet) followed by 0x00."""
    return cobs_encode(encode_packet(packet)) + b'\x00'


def decode_frame(frame: bytes) -> Packet:
    """Return the packet of one frame (with or without its trailing 0x00).

    :raises FrameError: (or a subclass) naming what is wrong.
    """
    if frame.endswith(b'\x00'):
        frame = frame[:-1]
    if len(frame) > MAX_ENCODED:
        raise LengthError(f'frame of {len(frame)} bytes exceeds the maximum {MAX_ENCODED}')
    return decode_packet(cobs_decode(frame))


def seq_gap(previous: int, current: int) -> int:
    """Return how many packets were skipped between sequence numbers ``previous`` and ``current``.

    0 when ``current`` follows ``previous``; a repeated number counts as a gap of 65535.
    """
    return (current - previous - 1) % SEQ_MODULO


@dataclass
class DeframerStats:
    """Counters of a :class:`Deframer`; every rejected frame increments exactly one error kind."""

    packets: int = 0
    crc_errors: int = 0
    cobs_errors: int = 0
    length_errors: int = 0  # includes frames overflowing MAX_ENCODED
    bytes_in: int = 0

    @property
    def errors(self) -> int:
        """Return the total number of rejected frames."""
        return self.crc_errors + self.cobs_errors + self.length_errors


@dataclass
class Deframer:
    """Split a byte stream into packets; resynchronise on the next 0x00 after any bad frame.

    Empty frames (consecutive delimiters) are ignored silently. Bytes beyond
    :data:`MAX_ENCODED` without a delimiter are discarded and count one length error.
    """

    stats: DeframerStats = field(default_factory=DeframerStats)
    last_error: str = ''
    _buf: bytearray = field(default_factory=bytearray, repr=False)
    _overflowed: bool = field(default=False, repr=False)

    def feed(self, data: bytes) -> list[Packet]:
        """Consume ``data`` and return the complete, valid packets it finishes, in order."""
        self.stats.bytes_in += len(data)
        # One split per read, not a scan per frame: this runs for every read at 1 kHz.
        *frames, tail = data.split(b'\x00')
        if frames and (self._buf or self._overflowed):
            self._append(frames[0])
            frames[0] = self._take()
        packets = []
        for raw in frames:
            if raw:
                packet = self._decode(raw)
                if packet is not None:
                    packets.append(packet)
        self._append(tail)
        return packets

    def _append(self, chunk: bytes) -> None:
        if self._overflowed or not chunk:
            return
        if len(self._buf) + len(chunk) > MAX_ENCODED:
            self._overflowed = True
            self._buf.clear()
            return
        self._buf += chunk

    def _take(self) -> bytes:
        """Return the buffered frame that a delimiter just ended (b'' after an overflow)."""
        if self._overflowed:
            self._overflowed = False
            self._length_error(_OVERLONG)
            return b''
        raw = bytes(self._buf)
        self._buf.clear()
        return raw

    def _length_error(self, text: str) -> None:
        self.stats.length_errors += 1
        self.last_error = text

    def _decode(self, raw: bytes) -> Packet | None:
        """Return the packet of one complete frame, or None (counted) if it is bad."""
        if len(raw) > MAX_ENCODED:
            self._length_error(_OVERLONG)
            return None
        try:
            packet = decode_packet(cobs_decode(raw))
        except CrcError as err:
            self.stats.crc_errors += 1
            self.last_error = str(err)
            return None
        except CobsError as err:
            self.stats.cobs_errors += 1
            self.last_error = str(err)
            return None
        except LengthError as err:
            self._length_error(str(err))
            return None
        self.stats.packets += 1
        return packet

    def reset(self) -> None:
        """Drop any partial frame (e.g. after the port was reopened); counters are kept."""
        self._buf.clear()
        self._overflowed = False
