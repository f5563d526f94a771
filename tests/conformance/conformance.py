"""Protocol conformance, written from ``docs/protocol.md`` and its vectors file alone.

Nothing here imports the project's codec (``trident_driver``) or firmware: layouts, type
bytes, codes and limits are read from the spec's text, CRC-16/CCITT-FALSE and COBS are
implemented from its section 1, and the fixed frames are the vectors file's golden frames.
:class:`Device` is a host session on any device's pty; the ``check_*`` functions are the
conformance checks (each raises :class:`AssertionError` naming what failed).

    python tests/conformance/conformance.py /dev/pts/N    # against a running device
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math
import os
import pathlib
import random
import re
import select
import struct
import sys
import termios
import time
import tty

DOCS = pathlib.Path(__file__).resolve().parents[2] / 'docs'
SPEC = (DOCS / 'protocol.md').read_text()
PACK = {'u8': 'B', 'u16': 'H', 'u32': 'I', 'i32': 'i', 'f32': 'f'}
MAX_FRAME = 246  # encoded frame without the delimiter, section 1


# The spec, read


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no xorout), bitwise."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def cobs_encode(raw: bytes) -> bytes:
    """Canonical COBS: no trailing empty block after a final 0xFF block."""
    out, block, last_full = bytearray(), bytearray(), False
    for byte in raw:
        last_full = False
        if byte == 0:
            out += bytes([len(block) + 1]) + block
            block.clear()
            continue
        block.append(byte)
        if len(block) == 254:
            out += b'\xff' + block
            block.clear()
            last_full = True
    if block or not last_full:
        out += bytes([len(block) + 1]) + block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes | None:
    """Decode COBS; None if a code byte runs past the end."""
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        if code == 0 or i + code > len(data):  # a block that runs past the end
            return None
        out += data[i + 1:i + code]
        i += code
        if code < 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def _codes(name: str) -> dict[str, int]:
    line = re.search(rf'^- `{name}` \(u\d+[^)]*\):(.*?)(?=^- |\Z)', SPEC, re.M | re.S).group(1)
    if name == 'StatusFlag':
        # \s+: a code and its name may sit on two lines of the spec (bit6 JOINT_LIMIT does)
        return {n: 1 << int(b) for b, n in re.findall(r'bit(\d+)\s+([A-Z_]+)', line)}
    return {n: int(v) for v, n in re.findall(r'(\d+)\s+([A-Z_]+)', line)}


TYPES = {name: int(t, 16) for t, name in re.findall(r'^\| (0x[0-9a-f]{2}) \| (\w+) \|', SPEC,
                                                     re.M)}
NAMES = {v: k for k, v in TYPES.items()}
HOST_TYPES = {n: t for n, t in TYPES.items() if t < 0x80}
ERROR = _codes('ErrorCode')
ABORT = _codes('AbortReason')
FLAG = _codes('StatusFlag')
PHASE = _codes('Phase')
OMEGA_MAX = struct.unpack('<f', bytes.fromhex(
    re.search(r'`OMEGA_MAX` is the binary32 `0x([0-9A-F]{8})`', SPEC).group(1))[::-1])[0]
VERSION_NUMBER = int(re.search(r'`PROTOCOL_VERSION = (\d+)`', SPEC).group(1))


def _layouts() -> dict[str, list[tuple[str, str]]]:
    layouts: dict[str, list[tuple[str, str]]] = {}
    for block in re.split(r'\n(?=\*\*[A-Z_]+\*\*)', SPEC):
        head = re.match(r'\*\*([A-Z_]+)\*\* \((\d+)', block)
        if not head:
            continue
        text = block.split('\n\n')[0] if '| offset |' not in block else block.split('\n\nJoint')[0]
        fields = [(int(o), f, t) for o, f, t in
                  re.findall(r'`(\d+): (\w+) (u8|u16|u32|i32|f32)', text)]
        fields += [(int(o), f, t) for o, f, t in
                   re.findall(r'^\| (\d+) \| (\w+) \| (u8|u16|u32|i32|f32) \|', text, re.M)]
        layouts[head.group(1)] = [(f, t) for _, f, t in sorted(fields)]
    for line in re.findall(r'^(.*): no payload\.', SPEC, re.M):
        layouts.update((name, []) for name in re.findall(r'\*\*([A-Z_]+)\*\*', line))
    return layouts


LAYOUTS = _layouts()


def _vectors() -> dict[str, bytes]:
    frames = {}
    for line in (DOCS / 'protocol_vectors.txt').read_text().splitlines():
        cols = line.split('|')
        if cols[0] == 'msg':
            frames[cols[1]] = bytes.fromhex(cols[6])
        elif cols[0] == 'bad':
            frames['bad:' + cols[1]] = bytes.fromhex(cols[2])
    return frames


GOLDEN = _vectors()


def packet(type_: int, seq: int, payload: bytes) -> bytes:
    """Return header + payload + CRC (before COBS)."""
    body = struct.pack('<BH', type_, seq & 0xFFFF) + payload
    return body + struct.pack('<H', crc16(body))


def frame(type_: int, seq: int, payload: bytes = b'') -> bytes:
    """Return the wire frame: COBS(packet) + 0x00."""
    return cobs_encode(packet(type_, seq, payload)) + b'\x00'


def payload(name: str, **fields: float) -> bytes:
    """Pack ``fields`` in the spec's layout of message ``name``."""
    return b''.join(struct.pack('<' + PACK[t], fields[f]) for f, t in LAYOUTS[name])


@dataclass(frozen=True)
class Message:
    """A decoded firmware message: type name, seq and fields (LOG: level and text)."""

    name: str
    seq: int
    fields: dict


def decode(raw: bytes) -> Message:
    """Decode one CRC-checked packet by the spec's layouts."""
    type_, seq = struct.unpack_from('<BH', raw)
    body = raw[3:-2]
    name = NAMES.get(type_, f'0x{type_:02x}')
    if name == 'LOG':
        return Message(name, seq, {'level': body[0], 'text': body[1:]})
    layout = LAYOUTS.get(name, [])
    fmt = '<' + ''.join(PACK[t] for _, t in layout)
    values = struct.unpack(fmt, body) if struct.calcsize(fmt) == len(body) else ()
    return Message(name, seq, dict(zip((f for f, _ in layout), values, strict=False)))


class Deframer:
    """The receiving rules of section 1, counting rejected chunks."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.overflow = False
        self.errors = 0

    def feed(self, data: bytes) -> list[bytes]:
        """Return the CRC-valid packets completed by ``data``."""
        out = []
        for byte in data:
            if byte:
                if len(self.buf) < MAX_FRAME:
                    self.buf.append(byte)
                else:
                    self.overflow = True
                continue
            chunk, overflow = bytes(self.buf), self.overflow
            self.buf.clear()
            self.overflow = False
            if not chunk and not overflow:
                continue
            raw = None if overflow else cobs_decode(chunk)
            if raw is None or len(raw) < 5 or crc16(raw[:-2]) != struct.unpack('<H',
                                                                             raw[-2:])[0]:
                self.errors += 1
                continue
            out.append(raw)
        return out


# A host session


class Device:
    """A host session on a device's pty: send frames, collect what it sends."""

    def __init__(self, path: str) -> None:
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
        tty.setraw(self.fd, termios.TCSANOW)  # no flush: keep what it sent since boot
        os.set_blocking(self.fd, False)
        self.deframer = Deframer()
        self.received: list[Message] = []
        self.raw = bytearray()
        self.seq = 0
        self._sent_at: dict[int, int] = {}  # seq -> len(received) when it was sent
        # Set by whoever started the device (section 3 "Clock", "Trips"): whether its clock
        # stamps ticks at exact multiples of 1000 us, and how to hold joint 2 beyond its trip
        # angle (True) or back at 0 (False); None: the joint-limit checks are skipped.
        self.tick_locked = False
        self.force_joint: Callable[[bool], None] | None = None

    def close(self) -> None:
        """Close the port."""
        os.close(self.fd)

    def write(self, data: bytes) -> None:
        """Write all of ``data``, reading meanwhile (the device may only take what fits)."""
        view = memoryview(data)
        while view:
            _, writable, _ = select.select([], [self.fd], [], 0.05)
            if writable:
                try:
                    view = view[os.write(self.fd, view):]
                except BlockingIOError:
                    pass
            self.pump(0.0)

    def send(self, name: str, **fields: float) -> int:
        """Send message ``name`` (fields by the spec's layout); return its seq."""
        return self.send_payload(TYPES[name], payload(name, **fields))

    def send_payload(self, type_: int, data: bytes) -> int:
        """Send any packet, valid or not for the application; return its seq."""
        seq, self.seq = self.seq, (self.seq + 1) & 0xFFFF
        self._sent_at[seq] = len(self.received)
        self.write(frame(type_, seq, data))
        return seq

    def pump(self, seconds: float) -> None:
        """Read what arrives for ``seconds`` (0: what is there now)."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if select.select([self.fd], [], [], max(0.0, left))[0]:
                try:
                    data = os.read(self.fd, 65536)
                except BlockingIOError:
                    data = b''
                self.raw += data
                self.received += [decode(p) for p in self.deframer.feed(data)]
            elif left <= 0:
                return

    def wait(self, predicate, timeout: float = 3.0) -> bool:
        """Read until ``predicate()`` holds or ``timeout`` passes."""
        end = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > end:
                return False
            self.pump(0.01)
        return True

    def of(self, name: str) -> list[Message]:
        """Return the received messages named ``name``."""
        return [m for m in self.received if m.name == name]

    def reply(self, seq: int, timeout: float = 3.0) -> Message:
        """Return the ACK or NACK of host packet ``seq``."""
        def find():
            since = self.received[self._sent_at.get(seq, 0):]
            return next((m for m in since if m.name in ('ACK', 'NACK') and m.fields.get(
                'acked_seq', m.fields.get('nacked_seq')) == seq), None)
        assert self.wait(lambda: find() is not None, timeout), f'no ACK/NACK of seq {seq}'
        return find()

    def expect(self, seq: int, code: str | None) -> None:
        """Assert that host packet ``seq`` got ACK (``code`` None) or NACK ``code``."""
        m = self.reply(seq)
        got = 'ACK' if m.name == 'ACK' else next(k for k, v in ERROR.items()
                                                 if v == m.fields['error'])
        assert got == (code or 'ACK'), f'seq {seq}: {got}, expected {code or "ACK"}'

    def telemetry(self, timeout: float = 3.0) -> Message:
        """Return a TELEMETRY sent after this call."""
        n = len(self.of('TELEMETRY'))
        assert self.wait(lambda: len(self.of('TELEMETRY')) > n, timeout), 'no TELEMETRY'
        return self.of('TELEMETRY')[-1]

    def handshake(self) -> Message:
        """Open a session (first: the golden HELLO of the vectors file); return VERSION."""
        n = len(self.of('VERSION'))
        if self.seq == 0:
            self.write(b'\x00' + GOLDEN[f'hello_v{VERSION_NUMBER}'])  # seq 0
            self.seq = 1
        else:
            self.send('HELLO', protocol_version=VERSION_NUMBER)
        assert self.wait(lambda: len(self.of('VERSION')) > n, 3.0), 'no VERSION after HELLO'
        return self.of('VERSION')[-1]

    def heartbeat(self) -> None:
        """Send a HEARTBEAT (never answered)."""
        self.send('HEARTBEAT', host_time_ms=int(time.monotonic() * 1000) & 0xFFFFFFFF)


def next_up(x: float) -> float:
    """Return the binary32 just above binary32 ``x``."""
    bits = struct.unpack('<I', struct.pack('<f', x))[0]
    bits = bits + 1 if x >= 0 else bits - 1
    return struct.unpack('<f', struct.pack('<I', bits))[0]


def next_down(x: float) -> float:
    """Return the binary32 just below binary32 ``x``."""
    return -next_up(-x)


def pulse(gamma_max: float, omega_c: float, omega_e: float, rest_time: float = 0.0,
          pulse_id: int = 1) -> dict:
    """Return PULSE fields."""
    return dict(pulse_id=pulse_id, gamma_max=gamma_max, omega_c=omega_c, omega_e=omega_e,
                rest_time=rest_time)


# The checks


def check_boot_byte(dev: Device) -> None:
    """Section 1: the first byte after boot is a 0x00."""
    assert dev.wait(lambda: len(dev.raw) > 0, 5.0), 'nothing sent after boot'
    assert dev.raw[0] == 0, f'first byte 0x{dev.raw[0]:02x}, not 0x00'


def check_handshake(dev: Device) -> None:
    """HELLO opens a session: VERSION, then TELEMETRY with HANDSHAKE."""
    version = dev.handshake()
    assert version.fields['protocol_version'] == VERSION_NUMBER
    assert version.fields['joint_limit_lo'] < 0 < version.fields['joint_limit_hi']
    assert dev.telemetry().fields['flags'] & FLAG['HANDSHAKE'], 'TELEMETRY without HANDSHAKE'


def check_version_mismatch(dev: Device) -> None:
    """A HELLO of another version: VERSION and NACK VERSION_MISMATCH, no session."""
    dev.write(b'\x00' + GOLDEN['hello_wrong_version'])  # seq 1
    dev.seq = 2
    dev.expect(1, 'VERSION_MISMATCH')
    assert dev.of('VERSION'), 'no VERSION answering the mismatched HELLO'
    dev.expect(dev.send('ENABLE'), 'NO_HANDSHAKE')


def check_nack_precedence(dev: Device) -> None:
    """Section 3 'Commands': the first failing check names the NACK."""
    expect = dev.expect
    expect(dev.send_payload(TYPES['TELEMETRY'], b''), 'UNKNOWN_TYPE')  # F->H type, any length
    expect(dev.send_payload(TYPES['VERSION'], bytes(20)), 'UNKNOWN_TYPE')
    expect(dev.send_payload(0x7F, b''), 'UNKNOWN_TYPE')
    expect(dev.send_payload(TYPES['ENABLE'], b'\x01'), 'BAD_LENGTH')  # length before session
    expect(dev.send_payload(TYPES['HELLO'], b'\x02'), 'BAD_LENGTH')
    expect(dev.send_payload(TYPES['HEARTBEAT'], b''), 'BAD_LENGTH')
    assert not dev.of('VERSION'), 'a HELLO of the wrong length was answered with VERSION'
    expect(dev.send('PULSE', **pulse(math.nan, 1.0, 1.0)), 'NO_HANDSHAKE')  # before values
    expect(dev.send('GAINS', kp=-1.0, kd=0.1), 'NO_HANDSHAKE')
    expect(dev.send('ESTOP'), None)  # always ACKed
    expect(dev.send('DISABLE'), None)
    dev.handshake()
    expect(dev.send('CONFIG', telemetry_rate_hz=200, watchdog_ms=2000), None)
    expect(dev.send('PULSE', **pulse(math.nan, 1.0, 1.0)), 'ESTOP_LATCHED')  # latch kept
    expect(dev.send('ENABLE'), None)
    expect(dev.send('DISABLE'), None)
    expect(dev.send('PULSE', **pulse(math.nan, 1.0, 1.0)), 'NOT_ENABLED')  # before values
    expect(dev.send('ENABLE'), None)
    expect(dev.send('PULSE', **pulse(math.nan, 1.0, 1.0)), 'BAD_VALUE')
    expect(dev.send('PULSE', **pulse(1.0, 1.0, 1.0, 0.5)), None)
    expect(dev.send('PULSE', **pulse(1.0, 1.0, 1.0)), 'BUSY')
    expect(dev.send('PULSE', **pulse(math.nan, 1.0, 1.0)), 'BAD_VALUE')  # values before BUSY


def check_range_boundaries(dev: Device) -> None:
    """Every range check at its exact binary32 boundary (section 3 'Commands' 4)."""
    version = dev.handshake()
    hi = version.fields['joint_limit_hi']
    # NACKs do not feed the watchdog: give this long run of refusals 2 s
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=200, watchdog_ms=2000), None)
    dev.expect(dev.send('ENABLE'), None)

    def pulse_reply(code, **fields):
        dev.expect(dev.send('PULSE', **pulse(**fields)), code)
        if code is None:  # a pulse runs now: stop it, re-enable
            dev.expect(dev.send('DISABLE'), None)
            dev.expect(dev.send('ENABLE'), None)

    ok = dict(gamma_max=0.5, omega_c=1.0, omega_e=1.0, rest_time=0.0)
    cases = [
        (None, 'gamma_max', hi), ('BAD_VALUE', 'gamma_max', next_up(hi)),
        ('BAD_VALUE', 'gamma_max', 0.0), (None, 'gamma_max', 1e-45),
        ('BAD_VALUE', 'gamma_max', -0.5),
        (None, 'omega_c', OMEGA_MAX), ('BAD_VALUE', 'omega_c', next_up(OMEGA_MAX)),
        (None, 'omega_c', -OMEGA_MAX), ('BAD_VALUE', 'omega_c', next_down(-OMEGA_MAX)),
        ('BAD_VALUE', 'omega_c', 0.0), ('BAD_VALUE', 'omega_c', math.inf),
        (None, 'omega_e', OMEGA_MAX), ('BAD_VALUE', 'omega_e', next_up(OMEGA_MAX)),
        ('BAD_VALUE', 'omega_e', 0.0), ('BAD_VALUE', 'omega_e', -1.0),
        (None, 'rest_time', 60.0), ('BAD_VALUE', 'rest_time', next_up(60.0)),
        ('BAD_VALUE', 'rest_time', -1e-45), ('BAD_VALUE', 'rest_time', math.nan),
    ]
    for code, field, value in cases:
        pulse_reply(code, **{**ok, field: value})
    for code, kp, kd in [(None, 20.0, 0.1), ('BAD_VALUE', next_up(20.0), 0.1),
                         (None, 0.0, 0.0), ('BAD_VALUE', -1e-45, 0.1),
                         (None, 1.0, 2.0), ('BAD_VALUE', 1.0, next_up(2.0)),
                         ('BAD_VALUE', math.nan, 0.1), ('BAD_VALUE', 1.0, math.inf)]:
        dev.expect(dev.send('GAINS', kp=kp, kd=kd), code)
    top = version.fields['max_telemetry_hz']
    for code, rate, watchdog in [(None, 0, 250), (None, top, 250), ('BAD_VALUE', top + 1, 250),
                                 (None, 200, 50), ('BAD_VALUE', 200, 49),
                                 (None, 200, 2000), ('BAD_VALUE', 200, 2001)]:
        dev.expect(dev.send('CONFIG', telemetry_rate_hz=rate, watchdog_ms=watchdog), code)


def check_watchdog(dev: Device) -> None:
    """Only accepted packets feed the watchdog; it is disarmed while the motors are off."""
    dev.handshake()
    dev.pump(0.6)  # disabled and silent beyond 250 ms: no trip
    assert not dev.telemetry().fields['flags'] & FLAG['WATCHDOG'], 'tripped while disabled'
    dev.expect(dev.send('ENABLE'), None)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:  # heartbeats every 20 ms keep it enabled
        dev.heartbeat()
        dev.pump(0.02)
    assert dev.telemetry().fields['flags'] & FLAG['ENABLED'], 'heartbeats did not feed it'
    start = time.monotonic()

    def tripped():
        t = dev.of('TELEMETRY')
        return t and t[-1].fields['flags'] & FLAG['WATCHDOG']
    while not tripped() and time.monotonic() - start < 3.0:  # junk every 20 ms
        dev.send_payload(0x7F, b'junk')
        dev.send('GAINS', kp=100.0, kd=0.1)
        dev.pump(0.02)
    assert tripped(), 'NACKed packets kept the motors enabled'
    assert not dev.of('TELEMETRY')[-1].fields['flags'] & FLAG['ENABLED']
    assert any(m.name == 'LOG' and m.fields['level'] == 2 for m in dev.received)  # WARN


def check_estop_latch(dev: Device) -> None:
    """ESTOP latches (flag, PULSE refused) until ENABLE."""
    dev.handshake()
    dev.expect(dev.send('ENABLE'), None)
    dev.expect(dev.send('ESTOP'), None)
    assert dev.telemetry().fields['flags'] & FLAG['ESTOP']
    dev.expect(dev.send('PULSE', **pulse(0.5, 1.0, 1.0)), 'ESTOP_LATCHED')
    dev.expect(dev.send('DISABLE'), None)
    dev.expect(dev.send('PULSE', **pulse(0.5, 1.0, 1.0)), 'ESTOP_LATCHED')  # still latched
    dev.expect(dev.send('ENABLE'), None)
    flags = dev.telemetry().fields['flags']
    assert flags & FLAG['ENABLED'] and not flags & FLAG['ESTOP']


def rx_errors(dev: Device) -> int:
    """Return TELEMETRY.rx_errors of a fresh sample."""
    return dev.telemetry().fields['rx_errors']


def check_framing_errors(dev: Device) -> None:
    """Each rejected chunk is one rx_error, empty frames none; the next frame is received."""
    dev.handshake()
    before = rx_errors(dev)
    bad = [v for k, v in GOLDEN.items() if k.startswith('bad:')]
    sent = b''.join(bad) + b'\x00\x00' + bytes(range(1, 200)) + b'\x00'
    dev.write(sent)
    expected = Deframer()
    expected.feed(b'\x00' + sent)
    seq = dev.send('GAINS', kp=1.0, kd=0.1)
    dev.expect(seq, None)  # resynchronised
    assert (rx_errors(dev) - before) % 65536 == expected.errors, (
        f'rx_errors went up by {(rx_errors(dev) - before) % 65536}, expected {expected.errors}')


def check_fuzz(dev: Device, frames: int, seed: int = 1) -> None:
    """Random frames: no crash or hang, exact rx_errors and NACKs, then everything answered."""
    rng = random.Random(seed)
    dev.handshake()
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=0, watchdog_ms=250), None)
    before = rx_errors_via_config(dev)
    unknown = [t for t in range(256) if t not in NAMES]
    expected_nacks: dict[int, str] = {}
    stream = bytearray()
    for _ in range(frames):
        kind = rng.random()
        seq = dev.seq
        if kind < 0.3:  # valid packet, a type the firmware must not accept
            type_ = rng.choice(unknown + [t for t in TYPES.values() if t >= 0x80])
            stream += frame(type_, seq, rng.randbytes(rng.randrange(0, 41)))
            expected_nacks[seq] = 'UNKNOWN_TYPE'
        elif kind < 0.5:  # a host type of the wrong length
            name = rng.choice(list(HOST_TYPES))
            size = len(payload(name, **{f: 0 for f, _ in LAYOUTS[name]}))
            n = rng.choice([k for k in range(0, 30) if k != size])
            stream += frame(HOST_TYPES[name], seq, rng.randbytes(n))
            expected_nacks[seq] = 'BAD_LENGTH'
        elif kind < 0.7:  # CRC damaged
            raw = bytearray(packet(0x7F, seq, rng.randbytes(rng.randrange(0, 20))))
            raw[rng.randrange(len(raw))] ^= 1 << rng.randrange(8)
            stream += cobs_encode(bytes(raw)) + b'\x00'
        elif kind < 0.9:  # random bytes
            stream += rng.randbytes(rng.randrange(1, 300)) + b'\x00'
        else:  # truncated valid frame
            f = frame(0x7F, seq, rng.randbytes(10))
            stream += f[:rng.randrange(1, len(f) - 1)] + b'\x00'
        dev.seq = (dev.seq + 1) & 0xFFFF
    reference = Deframer()
    accepted = reference.feed(bytes(stream))
    # Packets the reference accepts are the ones sent valid, plus random chunks that happen
    # to carry a good CRC (about 1 in 65536); those would get their own reply.
    dev.write(bytes(stream))
    last = dev.send('GAINS', kp=1.0, kd=0.1)
    assert dev.wait(lambda: any(m.name == 'ACK' and m.fields['acked_seq'] == last
                                for m in dev.received), 60.0), 'no answer after the fuzz (hang?)'
    nacks = {m.fields['nacked_seq']: m.fields['error'] for m in dev.of('NACK')}
    wrong = {seq: nacks.get(seq) for seq, code in expected_nacks.items()
             if nacks.get(seq) != ERROR[code]}
    assert not wrong, f'{len(wrong)} packets without their NACK, e.g. {list(wrong.items())[:5]}'
    # Every other NACK answers a random chunk that happened to pass the CRC: the replies add
    # up to the packets the spec's deframer accepts, none more.
    lucky = len(accepted) - len(expected_nacks)
    unexpected = [seq for seq in nacks if seq not in expected_nacks]
    assert lucky >= 0 and len(unexpected) <= lucky, (
        f'{len(unexpected)} NACKs of packets never sent valid ({lucky} lucky CRCs in the '
        f'stream), e.g. {unexpected[:5]}')
    after = rx_errors_via_config(dev)
    assert (after - before) % 65536 == reference.errors % 65536, (
        f'rx_errors +{(after - before) % 65536}, the spec says +{reference.errors}')
    dev.expect(dev.send('ENABLE'), None)  # every valid frame afterwards is answered
    dev.expect(dev.send('DISABLE'), None)


def rx_errors_via_config(dev: Device) -> int:
    """Read rx_errors: telemetry on for one sample, then off again."""
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=100, watchdog_ms=250), None)
    value = rx_errors(dev)
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=0, watchdog_ms=250), None)
    return value


def _since(dev: Device, index: int, *skip: str) -> list[Message]:
    return [m for m in dev.received[index:] if m.name not in skip]


def check_negative_zero(dev: Device) -> None:
    """Section 3 'Commands' 4: -0.0 is 0, in range for rest_time, kp, kd, not for the rest."""
    dev.handshake()
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=200, watchdog_ms=2000), None)
    dev.expect(dev.send('ENABLE'), None)
    dev.expect(dev.send('GAINS', kp=-0.0, kd=-0.0), None)
    dev.expect(dev.send('GAINS', kp=1.0, kd=0.1), None)
    for field in ('gamma_max', 'omega_c', 'omega_e'):
        fields = {**pulse(0.5, 1.0, 1.0), field: -0.0}
        dev.expect(dev.send('PULSE', **fields), 'BAD_VALUE')
    dev.expect(dev.send('PULSE', **pulse(0.5, 5.0, 5.0, rest_time=-0.0)), None)


def check_mismatched_hello_reply_order(dev: Device) -> None:
    """A mismatched HELLO mid-pulse: VERSION, ABORTED (HELLO), NACK, LOG ERROR; then silence."""
    dev.handshake()
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=200, watchdog_ms=2000), None)
    dev.expect(dev.send('ENABLE'), None)
    dev.expect(dev.send('PULSE', **pulse(0.5, 0.5, 0.5, rest_time=5.0, pulse_id=9)), None)
    index = len(dev.received)
    seq = dev.send('HELLO', protocol_version=VERSION_NUMBER + 1)
    dev.expect(seq, 'VERSION_MISMATCH')
    dev.pump(0.3)
    got = _since(dev, index, 'TELEMETRY', 'FW_HEARTBEAT')
    start = next(i for i, m in enumerate(got) if m.name == 'VERSION')
    names = [m.name for m in got[start:]]
    assert names == ['VERSION', 'PULSE_EVENT', 'NACK', 'LOG'], names
    event, log = got[start + 1], got[start + 3]
    assert (event.fields['pulse_id'], event.fields['phase'], event.fields['reason']) == (
        9, PHASE['ABORTED'], ABORT['HELLO']), event.fields
    assert log.fields['level'] == 3, log.fields  # ERROR
    after = dev.received.index(got[start])
    assert not [m for m in dev.received[after:] if m.name in ('TELEMETRY', 'FW_HEARTBEAT')], \
        'TELEMETRY or FW_HEARTBEAT after the session closed'


def check_watchdog_trip_timing(dev: Device) -> None:
    """Trip watchdog_ms + 1 ticks after the feeding tick; that tick's TELEMETRY shows it."""
    dev.handshake()
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=1000, watchdog_ms=100), None)
    dev.expect(dev.send('ENABLE'), None)
    dev.expect(dev.send('PULSE', **pulse(0.5, 0.5, 0.5, rest_time=5.0, pulse_id=4)), None)

    def events(phase: str) -> list[Message]:
        return [m for m in dev.of('PULSE_EVENT') if m.fields['pulse_id'] == 4
                and m.fields['phase'] == PHASE[phase]]
    assert dev.wait(lambda: events('ABORTED'), 3.0), 'no watchdog trip'
    dev.pump(0.05)
    fed, trip = events('COMPRESSING')[0], events('ABORTED')[0]
    assert trip.fields['reason'] == ABORT['WATCHDOG'], trip.fields
    delay = (trip.fields['fw_time_us'] - fed.fields['fw_time_us']) % 2**32
    want = 101_000
    # A clock read at each tick (fw_host) stamps a late tick late: no upper bound but the load.
    lo, hi = (want - 100, want + 100) if dev.tick_locked else (want - 20_000, want + 500_000)
    assert lo <= delay <= hi, f'trip {delay} us after the feeding tick, not {want}'
    same = [m for m in dev.of('TELEMETRY') if m.fields['fw_time_us'] == trip.fields[
        'fw_time_us']]
    assert same, 'no TELEMETRY in the tick that tripped (1000 Hz)'
    flags = same[0].fields['flags']
    assert flags & FLAG['WATCHDOG'] and not flags & FLAG['ENABLED'], f'flags 0x{flags:04x}'
    assert same[0].fields['duty1'] == 0.0 and same[0].fields['duty2'] == 0.0
    order = dev.received.index(same[0])
    assert dev.received.index(trip) < order, 'the TELEMETRY came before the ABORTED'
    log = next(i for i, m in enumerate(dev.received) if m.name == 'LOG' and
               m.fields['level'] == 2 and i > dev.received.index(trip))
    assert log < order, 'the TELEMETRY came before the LOG WARN of its tick'


def check_clock_and_fw_heartbeat(dev: Device) -> None:
    """FW_HEARTBEAT every 100th tick: 100 ms apart on its clock, exactly if tick-locked."""
    dev.handshake()
    dev.pump(1.6)
    beats = [m.fields['fw_time_us'] for m in dev.of('FW_HEARTBEAT')]
    assert len(beats) >= 10, f'{len(beats)} FW_HEARTBEATs in 1.6 s'
    steps = [(b - a) % 2**32 for a, b in zip(beats, beats[1:], strict=False)]
    median = sorted(steps)[len(steps) // 2]
    if dev.tick_locked:
        assert median == 100_000, steps
        assert all(s % 1000 == 0 and s >= 100_000 for s in steps), steps  # skips: later
    else:
        assert abs(median - 100_000) <= 2000, steps


def check_motors_stay_enabled_after_done(dev: Device) -> None:
    """After DONE the PD holds 0 with the motors enabled; TELEMETRY keeps id and phase."""
    dev.handshake()
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=200, watchdog_ms=2000), None)
    dev.expect(dev.send('ENABLE'), None)
    dev.expect(dev.send('PULSE', **pulse(0.3, 5.0, 5.0, pulse_id=6)), None)
    assert dev.wait(lambda: any(m.fields['phase'] == PHASE['DONE']
                                for m in dev.of('PULSE_EVENT')), 3.0), 'no DONE'
    dev.pump(0.2)
    t = dev.telemetry().fields
    assert t['flags'] & FLAG['ENABLED'] and not t['flags'] & FLAG['PULSE_ACTIVE'], t
    assert (t['pulse_id'], t['phase']) == (6, PHASE['DONE']), t


def check_enable_during_a_pulse(dev: Device) -> None:
    """ENABLE while enabled is ACKed and leaves the running pulse running to DONE."""
    dev.handshake()
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=200, watchdog_ms=2000), None)
    dev.expect(dev.send('ENABLE'), None)
    dev.expect(dev.send('PULSE', **pulse(0.5, 2.0, 2.0, rest_time=0.1, pulse_id=5)), None)
    dev.expect(dev.send('ENABLE'), None)
    assert dev.wait(lambda: any(m.fields['phase'] in (PHASE['DONE'], PHASE['ABORTED'])
                                for m in dev.of('PULSE_EVENT')), 3.0), 'the pulse never ended'
    phases = [m.fields['phase'] for m in dev.of('PULSE_EVENT') if m.fields['pulse_id'] == 5]
    assert phases == [PHASE[p] for p in ('COMPRESSING', 'EXTENDING', 'RESTING', 'DONE')], phases


def check_joint_limit_trip_and_enable_order(dev: Device) -> None:
    """A joint beyond its trip: the flag, ENABLE refused BAD_VALUE after the session check."""
    if dev.force_joint is None:
        return  # needs a way to move the joint (section 3 "Trips")
    dev.force_joint(True)
    time.sleep(0.3)
    dev.expect(dev.send('ENABLE'), 'NO_HANDSHAKE')  # the session check comes first
    dev.expect(dev.send_payload(TYPES['ENABLE'], b'\x00'), 'BAD_LENGTH')
    version = dev.handshake().fields
    t = dev.telemetry().fields
    gamma = t['count2'] * 2 * math.pi / version['counts_per_rev']
    assert abs(gamma) > version['joint_limit_hi'] and t['flags'] & FLAG['JOINT_LIMIT'], t
    n = len(dev.received)
    dev.expect(dev.send('ENABLE'), 'BAD_VALUE')
    assert dev.wait(lambda: any(m.name == 'LOG' and m.fields['level'] == 3
                                for m in dev.received[n:]), 1.0), 'no LOG ERROR'
    dev.force_joint(False)
    assert dev.wait(lambda: not dev.telemetry().fields['flags'] & FLAG['JOINT_LIMIT'], 3.0)
    dev.expect(dev.send('ENABLE'), None)


def check_runaway_trip(dev: Device) -> None:
    """On a device with joint 1's encoder reversed: a pulse runs away, RUNAWAY trips it."""
    version = dev.handshake().fields
    dev.expect(dev.send('CONFIG', telemetry_rate_hz=200, watchdog_ms=2000), None)
    dev.expect(dev.send('ENABLE'), None)
    n = len(dev.received)
    dev.expect(dev.send('PULSE', **pulse(0.5, 2.0, 2.0, rest_time=1.0, pulse_id=8)), None)

    def aborted() -> Message | None:
        return next((m for m in dev.received[n:] if m.name == 'PULSE_EVENT'
                     and m.fields['phase'] == PHASE['ABORTED']), None)
    assert dev.wait(lambda: aborted() is not None, 2.0), 'no ABORTED: the runaway ran on'
    assert aborted().fields['reason'] == ABORT['RUNAWAY'], aborted()
    assert any(m.name == 'LOG' and m.fields['level'] == 3 for m in dev.received[n:]), 'no LOG'
    t = dev.telemetry().fields
    assert t['flags'] & FLAG['RUNAWAY'] and not t['flags'] & FLAG['ENABLED'], t
    scale = 2 * math.pi / version['counts_per_rev']
    peak = max(abs(m.fields['count1']) * scale for m in dev.received[n:]
               if m.name == 'TELEMETRY')
    assert peak < version['joint_limit_hi'], f'tripped at {math.degrees(peak):.1f} deg only'
    dev.expect(dev.send('ENABLE'), None)  # ENABLE clears the flag
    assert dev.wait(lambda: not dev.telemetry().fields['flags'] & FLAG['RUNAWAY'], 1.0)
    dev.expect(dev.send('DISABLE'), None)


def check_undervoltage_refuses_enable(dev: Device) -> None:
    """On a device whose battery is below the cutoff: flag UNDERVOLTAGE, ENABLE BAD_VALUE."""
    dev.handshake()
    t = dev.telemetry().fields
    assert t['flags'] & FLAG['UNDERVOLTAGE'] and not t['flags'] & FLAG['LOW_VOLTAGE'], t
    n = len(dev.received)
    dev.expect(dev.send('ENABLE'), 'BAD_VALUE')
    assert dev.wait(lambda: any(m.name == 'LOG' and m.fields['level'] == 3
                                for m in dev.received[n:]), 1.0), 'no LOG ERROR'


def check_current_offset_flag(dev: Device) -> None:
    """On a device with a current sensor off zero: flag CURRENT_OFFSET, ENABLE still ACKed."""
    dev.handshake()
    assert dev.wait(lambda: dev.telemetry().fields['flags'] & FLAG['CURRENT_OFFSET'], 1.0)
    dev.expect(dev.send('ENABLE'), None)
    dev.expect(dev.send('DISABLE'), None)


# Checks that need a device started with a fault (both implementations take these flags).
FAULT_CHECKS = {
    check_runaway_trip: ['--reverse-encoder', '1'],
    check_undervoltage_refuses_enable: ['--battery-voltage', '8.5'],
    check_current_offset_flag: ['--current-offset', '1=0.3'],
}

CHECKS = [check_boot_byte, check_handshake, check_version_mismatch, check_nack_precedence,
          check_range_boundaries, check_watchdog, check_estop_latch, check_framing_errors,
          check_negative_zero, check_mismatched_hello_reply_order, check_watchdog_trip_timing,
          check_clock_and_fw_heartbeat, check_motors_stay_enabled_after_done,
          check_enable_during_a_pulse, check_joint_limit_trip_and_enable_order]


def main(argv: list[str] | None = None) -> int:
    """Run every check against the device at ``argv[0]`` (a fresh one: the boot byte)."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print('usage: conformance.py PTY', file=sys.stderr)
        return 2
    failed = 0
    for check in [*CHECKS, lambda d: check_fuzz(d, 100_000)]:
        dev = Device(args[0])
        try:
            check(dev)
            print(f'ok   {getattr(check, "__name__", "fuzz")}')
        except AssertionError as err:
            failed += 1
            print(f'FAIL {getattr(check, "__name__", "fuzz")}: {err}')
        finally:
            dev.close()
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
