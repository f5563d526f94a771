from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

from trident_driver.framing import (
    MAX_FRAME,
    MAX_PAYLOAD,
    CobsError,
    CrcError,
    Deframer,
    LengthError,
    Packet,
    cobs_decode,
    cobs_encode,
    crc16,
    decode_frame,
    encode_frame,
    encode_packet,
    seq_gap,
)
from trident_driver.messages import (
    MESSAGES,
    DecodeError,
    ErrorCode,
    Log,
    PulseCmd,
    Telemetry,
    decode,
    encode,
)


def crc16_bitwise(data: bytes) -> int:
    """Independent bit-by-bit CRC-16/CCITT-FALSE."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def test_crc_matches_the_published_check_value():
    assert crc16(b'123456789') == 0x29B1


@settings(deadline=None)  # the shared 2-core machine stalls at times
@given(st.binary(max_size=300))
def test_crc_matches_an_independent_bitwise_implementation(data):
    assert crc16(data) == crc16_bitwise(data)


@settings(deadline=None)  # the shared 2-core machine stalls at times
@given(st.binary(max_size=600))
def test_cobs_round_trips_and_never_emits_zero(data):
    encoded = cobs_encode(data)
    assert 0 not in encoded
    assert len(encoded) <= len(data) + 1 + len(data) // 254
    assert cobs_decode(encoded) == data


def test_cobs_rejects_block_running_past_the_end():
    with pytest.raises(CobsError, match='invalid COBS frame of 3 bytes: not enough input'):
        cobs_decode(b'\x05\x11\x22')


def test_cobs_rejects_a_zero_byte_inside_a_frame():
    with pytest.raises(CobsError, match='invalid COBS frame of 4 bytes: zero byte'):
        cobs_decode(b'\x02\x11\x00\x01')


def test_cobs_rejects_empty_frame():
    with pytest.raises(CobsError, match='empty'):
        cobs_decode(b'')


def test_packet_with_flipped_bit_fails_crc():
    raw = bytearray(encode_packet(Packet(0x06, 9, bytes(range(20)))))
    raw[7] ^= 0x10
    with pytest.raises(CrcError, match='CRC mismatch'):
        decode_frame(cobs_encode(bytes(raw)))


def test_oversized_payload_is_refused_when_encoding():
    with pytest.raises(LengthError, match='exceeds 240'):
        encode_packet(Packet(0x86, 0, bytes(MAX_PAYLOAD + 1)))


def test_largest_packet_fits_the_maximum_frame():
    frame = encode_frame(Packet(0x86, 1, bytes(MAX_PAYLOAD)))
    assert len(frame) <= MAX_FRAME
    frame = encode_frame(Packet(0x86, 1, b'\x01' * MAX_PAYLOAD))
    assert len(frame) <= MAX_FRAME


def test_sequence_gap_handles_wraparound():
    assert seq_gap(65535, 0) == 0
    assert seq_gap(65534, 1) == 2
    assert seq_gap(10, 11) == 0


@st.composite
def packets(draw):
    return Packet(draw(st.integers(0, 255)), draw(st.integers(0, 65535)),
                  draw(st.binary(max_size=MAX_PAYLOAD)))


@settings(deadline=None)  # the shared 2-core machine stalls at times
@given(st.lists(packets(), max_size=8), st.lists(st.integers(1, 40), min_size=1, max_size=20))
def test_deframer_returns_every_packet_whatever_the_chunking(pkts, cuts):
    stream = b''.join(encode_frame(p) for p in pkts)
    deframer, out, pos, i = Deframer(), [], 0, 0
    while pos < len(stream):
        step = cuts[i % len(cuts)]
        out += deframer.feed(stream[pos:pos + step])
        pos, i = pos + step, i + 1
    assert out == pkts
    assert deframer.stats.errors == 0


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400), packets())
def test_deframer_resynchronises_within_one_frame_after_garbage(garbage, packet):
    deframer = Deframer()
    deframer.feed(garbage)
    # The delimiter ends whatever the garbage left; the next frame must come through intact.
    assert deframer.feed(b'\x00' + encode_frame(packet)) == [packet]


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400))
def test_deframer_never_raises_on_arbitrary_bytes(data):
    deframer = Deframer()
    for packet in deframer.feed(data):
        assert isinstance(packet, Packet)
    assert deframer.stats.bytes_in == len(data)


def test_overlong_frame_counts_one_length_error_then_resyncs():
    deframer = Deframer()
    good = Packet(0x03, 4)
    out = deframer.feed(b'\x01' * 1000 + b'\x00' + encode_frame(good))
    assert out == [good]
    assert deframer.stats.length_errors == 1
    assert 'without a delimiter' in deframer.last_error


def test_each_bad_frame_counts_exactly_one_error_kind():
    deframer = Deframer()
    good = encode_packet(Packet(0x03, 1))
    bad_crc = cobs_encode(good[:-1] + bytes([good[-1] ^ 1])) + b'\x00'
    deframer.feed(bad_crc + b'\x05\x01\x00' + cobs_encode(good[:2]) + b'\x00')
    s = deframer.stats
    assert (s.crc_errors, s.cobs_errors, s.length_errors, s.packets) == (1, 1, 1, 0)


finite32 = st.floats(allow_nan=False, allow_infinity=False, width=32)


@settings(deadline=None)  # the shared 2-core machine stalls at times
@given(st.integers(0, 2**32 - 1), finite32, finite32, finite32, finite32, st.integers(0, 65535))
def test_pulse_message_round_trips_bit_exactly(pid, g, wc, we, rest, seq):
    msg = PulseCmd(pid, g, wc, we, rest)
    assert decode(decode_frame(encode(msg, seq))) == msg


def test_nan_survives_the_codec_so_the_receiver_can_reject_it():
    out = decode(decode_frame(encode(PulseCmd(1, math.nan, 1.0, 1.0, 0.0), 0)))
    assert math.isnan(out.gamma_max)


@settings(deadline=None)  # the shared 2-core machine stalls at times
@given(st.sampled_from(sorted(MESSAGES)), st.binary(max_size=MAX_PAYLOAD))
def test_decoding_arbitrary_payloads_either_succeeds_or_raises_decode_error(msg_type, payload):
    try:
        msg = decode(Packet(msg_type, 0, payload))
    except DecodeError as err:
        assert err.code == ErrorCode.BAD_LENGTH
    else:
        assert msg.payload() == payload


def test_unknown_type_is_a_decode_error_with_its_code():
    with pytest.raises(DecodeError, match='unknown message type 0x42') as info:
        decode(Packet(0x42, 0, b''))
    assert info.value.code == ErrorCode.UNKNOWN_TYPE


def test_wrong_telemetry_length_names_the_type_and_sizes():
    with pytest.raises(DecodeError, match='TELEMETRY payload is 48 bytes, expected 49'):
        decode(Packet(int(Telemetry.TYPE), 0, bytes(48)))


def test_log_text_is_truncated_to_fit_the_payload():
    msg = Log(2, b'x' * 500)
    assert len(msg.payload()) == MAX_PAYLOAD
