"""docs/protocol_vectors.txt checked against docs/protocol.md by a reader written from the spec.

Nothing here imports trident_driver: the layouts are read from the spec's section 2 text, and
CRC-16/CCITT-FALSE and COBS are implemented from section 1's definitions. So a vector that the
codec generated wrongly (and that the codec therefore agrees with) fails here.
"""
from __future__ import annotations

import pathlib
import re
import struct

import pytest

DOCS = pathlib.Path(__file__).resolve().parents[3] / 'docs'
SPEC = (DOCS / 'protocol.md').read_text()
VECTOR_LINES = [line for line in (DOCS / 'protocol_vectors.txt').read_text().splitlines()
                if line and not line.startswith('#')]
PACK = {'u8': 'B', 'u16': 'H', 'u32': 'I', 'i32': 'i', 'f32': 'f'}


def crc16_ccitt_false(data: bytes) -> int:
    """Poly 0x1021, init 0xFFFF, no reflection, no xorout (section 1), bit by bit."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def cobs(raw: bytes) -> bytes:
    """Canonical COBS (section 1): no trailing empty block after a final 0xFF block."""
    out, block = bytearray(), bytearray()
    for byte in raw:
        if byte == 0:
            out += bytes([len(block) + 1]) + block
            block.clear()
            continue
        block.append(byte)
        if len(block) == 254:
            out += b'\xff' + block
            block.clear()
            last_full = True
            continue
        last_full = False
    if block or not raw or raw[-1] == 0 or not last_full:
        out += bytes([len(block) + 1]) + block
    return bytes(out)


def spec_types() -> dict[int, str]:
    """Type byte -> name, from the section 2 table."""
    return {int(t, 16): name for t, name in re.findall(r'^\| (0x[0-9a-f]{2}) \| (\w+) \|',
                                                       SPEC, re.M)}


def spec_layouts() -> dict[str, list[tuple[int, str, str]]]:
    """Message name -> [(offset, field, type)], from sections 2.1 and 2.2 (inline or table)."""
    layouts: dict[str, list[tuple[int, str, str]]] = {}
    for block in re.split(r'\n(?=\*\*[A-Z_]+\*\*)', SPEC):
        head = re.match(r'\*\*([A-Z_]+)\*\* \((\d+)', block)
        if not head:
            continue
        text = block.split('\n\n')[0] if '| offset |' not in block else block.split('\n\nJoint')[0]
        fields = [(int(o), f, t) for o, f, t in
                  re.findall(r'`(\d+): (\w+) (u8|u16|u32|i32|f32)', text)]
        fields += [(int(o), f, t) for o, f, t in
                   re.findall(r'^\| (\d+) \| (\w+) \| (u8|u16|u32|i32|f32) \|', text, re.M)]
        layouts[head.group(1)] = sorted(fields)
    for line in re.findall(r'^(.*): no payload\.', SPEC, re.M):
        layouts.update((name, []) for name in re.findall(r'\*\*([A-Z_]+)\*\*', line))
    return layouts


TYPES, LAYOUTS = spec_types(), spec_layouts()


def records(kind: str) -> list[list[str]]:
    return [line.split('|')[1:] for line in VECTOR_LINES if line.split('|')[0] == kind]


def test_the_spec_reader_finds_every_message_and_its_size():
    sizes = {name: int(size) for name, size in re.findall(r'\*\*([A-Z_]+)\*\* \((\d+)', SPEC)}
    assert len(TYPES) == 15
    for name, fields in LAYOUTS.items():
        if name == 'LOG' or not fields:
            continue
        offset = 0
        for at, _field, kind in fields:
            assert at == offset, (name, fields)  # packed, in order
            offset += struct.calcsize(PACK[kind])
        assert offset == sizes[name], name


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
    layout = LAYOUTS[TYPES[msg_type]]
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
