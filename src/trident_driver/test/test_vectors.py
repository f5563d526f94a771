"""The Python codec against docs/protocol_vectors.txt.

The vectors themselves are checked against docs/protocol.md, independently of this codec, in
tests/conformance/test_vectors_against_spec.py.
"""
from __future__ import annotations

import pathlib

import pytest

from trident_driver import vectors
from trident_driver.framing import (
    CobsError,
    CrcError,
    Deframer,
    LengthError,
    cobs_decode,
    cobs_encode,
    crc16,
    decode_frame,
    encode_packet,
)
from trident_driver.messages import MESSAGES, decode, encode

PATH = pathlib.Path(__file__).resolve().parents[3] / 'docs' / 'protocol_vectors.txt'
RECORDS = vectors.parse(PATH.read_text().splitlines())


def of_kind(kind):
    return [r.columns for r in RECORDS if r.kind == kind]


def test_committed_vectors_file_equals_the_generator_output():
    assert PATH.read_text() == vectors.generate(), 'regenerate: python -m trident_driver.vectors'


def test_vectors_cover_every_message_type():
    types = {int(cols[1], 16) for cols in of_kind('msg')}
    assert types == set(MESSAGES)


@pytest.mark.parametrize('data,crc', of_kind('crc'))
def test_crc_vector(data, crc):
    assert crc16(bytes.fromhex(data)) == int(crc, 16)


@pytest.mark.parametrize('raw,encoded', of_kind('cobs'))
def test_cobs_vector(raw, encoded):
    assert cobs_encode(bytes.fromhex(raw)).hex() == encoded
    assert cobs_decode(bytes.fromhex(encoded)).hex() == raw


@pytest.mark.parametrize('name,type_,seq,fields,packet_hex,frame_hex', of_kind('msg'),
                         ids=[c[0] for c in of_kind('msg')])
def test_message_vector(name, type_, seq, fields, packet_hex, frame_hex):
    message = vectors.parse_fields(vectors.message_class(type_), fields)
    frame = encode(message, int(seq))
    assert frame.hex() == frame_hex
    assert cobs_decode(frame[:-1]).hex() == packet_hex
    assert decode(decode_frame(bytes.fromhex(frame_hex))) == message


ERRORS = {'crc': CrcError, 'cobs': CobsError, 'length': LengthError}


@pytest.mark.parametrize('name,frame_hex,kind', of_kind('bad'), ids=[c[0] for c in of_kind('bad')])
def test_bad_frame_vector_is_rejected_with_its_kind(name, frame_hex, kind):
    frame = bytes.fromhex(frame_hex)
    deframer = Deframer()
    assert deframer.feed(frame) == []
    counts = {'crc': deframer.stats.crc_errors, 'cobs': deframer.stats.cobs_errors,
              'length': deframer.stats.length_errors}
    assert counts[kind] == 1 and deframer.stats.errors == 1
    with pytest.raises(ERRORS[kind]):
        decode_frame(frame)


@pytest.mark.parametrize('bytewise', [False, True])
@pytest.mark.parametrize('name,data,packets,errors', of_kind('stream'),
                         ids=[c[0] for c in of_kind('stream')])
def test_stream_vector(name, data, packets, errors, bytewise):
    stream = bytes.fromhex(data)
    deframer, out = Deframer(), []
    chunks = [stream[i:i + 1] for i in range(len(stream))] if bytewise else [stream]
    for chunk in chunks:
        out += deframer.feed(chunk)
    expected = [] if packets == '-' else packets.split(',')
    assert [encode_packet(p).hex() for p in out] == expected
    assert deframer.stats.errors == int(errors)


def test_malformed_vector_line_is_refused():
    with pytest.raises(vectors.VectorFormatError, match="'msg' with 2 columns"):
        vectors.parse(['msg|a|b'])


def test_missing_field_is_refused():
    with pytest.raises(vectors.VectorFormatError, match="field 'kd' missing"):
        vectors.parse_fields(MESSAGES[0x07], 'kp=1.0')
