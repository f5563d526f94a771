"""docs/protocol_vectors.txt checked against docs/protocol.md by a reader written from the spec.

Nothing here imports trident_driver: the spec reader of conformance.py reads the layouts from
the spec's section 2 text and implements CRC-16/CCITT-FALSE and COBS from section 1. So a
vector that the codec generated wrongly (and that the codec therefore agrees with) fails here.
"""
from __future__ import annotations

import importlib.util
import pathlib
import re
import struct
import sys

import pytest

_spec = importlib.util.spec_from_file_location('conformance', pathlib.Path(__file__).parent /
                                               'conformance.py')
conformance = importlib.util.module_from_spec(_spec)
sys.modules.setdefault('conformance', conformance)
_spec.loader.exec_module(conformance)
SPEC, LAYOUTS, TYPES, PACK = (conformance.SPEC, conformance.LAYOUTS, conformance.NAMES,
                              conformance.PACK)
crc16_ccitt_false, cobs = conformance.crc16, conformance.cobs_encode
VECTOR_LINES = [line for line in (conformance.DOCS / 'protocol_vectors.txt').read_text()
                .splitlines() if line and not line.startswith('#')]


def records(kind: str) -> list[list[str]]:
    return [line.split('|')[1:] for line in VECTOR_LINES if line.split('|')[0] == kind]


def test_the_spec_reader_finds_every_message_and_its_size():
    sizes = {name: int(size) for name, size in re.findall(r'\*\*([A-Z_]+)\*\* \((\d+)', SPEC)}
    assert len(TYPES) == 15
    for name, fields in LAYOUTS.items():
        if name == 'LOG' or not fields:
            continue
        assert sum(struct.calcsize(PACK[kind]) for _, kind in fields) == sizes[name], name


def test_crc_and_cobs_references_match_the_spec_check_values():
    assert crc16_ccitt_false(b'123456789') == 0x29B1  # section 1
    assert cobs(b'\x11\x22\x00\x33') == bytes.fromhex('0311220233')  # Cheshire & Baker


@pytest.mark.parametrize('data,crc', records('crc'))
def test_crc_vector_against_the_spec(data, crc):
    assert crc16_ccitt_false(bytes.fromhex(data)) == int(crc, 16)


@pytest.mark.parametrize('raw,encoded', records('cobs'))
def test_cobs_vector_against_the_spec(raw, encoded):
    assert cobs(bytes.fromhex(raw)).hex() == encoded


@pytest.mark.parametrize('name,type_,seq,fields,packet_hex,frame_hex', records('msg'),
                         ids=[r[0] for r in records('msg')])
def test_message_vector_against_the_spec_layouts(name, type_, seq, fields, packet_hex,
                                                 frame_hex):
    msg_type = int(type_, 16)
    values = dict(pair.split('=', 1) for pair in fields.split(';') if pair)
    layout = [(0, f, t) for f, t in LAYOUTS[TYPES[msg_type]]]
    if TYPES[msg_type] == 'LOG':  # level u8, then the text bytes
        payload = bytes([int(values['level'])]) + bytes.fromhex(values['text'])
    else:
        assert [f for _, f, _ in layout] == list(values), 'fields in spec order'
        payload = b''.join(
            struct.pack('<' + PACK[kind], float(values[f]) if kind == 'f32' else int(values[f]))
            for _, f, kind in layout)
    body = struct.pack('<BH', msg_type, int(seq)) + payload
    packet = body + struct.pack('<H', crc16_ccitt_false(body))
    assert packet.hex() == packet_hex
    assert (cobs(packet) + b'\x00').hex() == frame_hex
