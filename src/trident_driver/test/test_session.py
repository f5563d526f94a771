from __future__ import annotations

import math

import pytest

from trident_driver.framing import Deframer, Packet
from trident_driver.messages import (
    PROTOCOL_VERSION,
    FwHeartbeat,
    Heartbeat,
    Hello,
    Telemetry,
    Version,
    decode,
)
from trident_driver.session import HandshakeError, HostSession, LinkState, check_version


def packet(message, seq):
    return Packet(int(message.TYPE), seq, message.payload())


def sent(data: bytes):
    return [decode(p) for p in Deframer().feed(data)]


def test_opening_the_port_sends_a_delimiter_then_hello():
    session = HostSession()
    data = session.opened(0.0)
    assert data[0] == 0
    assert sent(data) == [Hello(PROTOCOL_VERSION)]
    assert session.state is LinkState.HANDSHAKE


def test_hello_is_repeated_until_version_arrives_then_heartbeats_follow():
    session = HostSession(hello_period=0.2, heartbeat_period=0.1)
    session.opened(0.0)
    assert sent(session.poll(0.1)[0]) == []
    assert sent(session.poll(0.25)[0]) == [Hello()]
    session.receive(packet(Version(), 0), 0.3)
    assert session.state is LinkState.UP
    assert session.firmware.counts_per_rev == pytest.approx(909.72, rel=1e-6)
    assert isinstance(sent(session.poll(0.3)[0])[0], Heartbeat)
    assert sent(session.poll(0.35)[0]) == []
    assert isinstance(sent(session.poll(0.41)[0])[0], Heartbeat)


def test_version_mismatch_names_both_versions_and_keeps_the_link_down():
    session = HostSession()
    session.opened(0.0)
    session.receive(packet(Version(protocol_version=7), 0), 0.1)
    assert session.state is LinkState.MISMATCH
    assert 'firmware speaks protocol version 7, this driver speaks 3' in session.error
    assert sent(session.poll(1.0)[0]) == []  # no HELLO spam: retried after 5 s
    assert sent(session.poll(5.2)[0]) == [Hello()]


@pytest.mark.parametrize('cpr', [0.0, -5.0, math.nan])
def test_bad_counts_per_rev_is_refused(cpr):
    with pytest.raises(HandshakeError, match='counts_per_rev'):
        check_version(Version(counts_per_rev=cpr))


def test_silence_beyond_the_link_timeout_is_a_link_loss_and_rehandshake():
    session = HostSession(link_timeout=0.5)
    session.opened(0.0)
    session.receive(packet(Version(), 0), 0.1)
    session.receive(packet(FwHeartbeat(), 1), 0.5)
    assert session.poll(0.9)[1] is False
    frames, lost = session.poll(1.01)
    assert lost and session.state is LinkState.HANDSHAKE
    assert 'no frame from the firmware for 0.5 s' in session.error
    assert Hello() in sent(frames)
    assert session.stats.link_losses == 1


def test_sequence_gaps_count_missing_packets_across_wraparound():
    session = HostSession()
    session.opened(0.0)
    session.receive(packet(Version(), 65534), 0.0)
    session.receive(packet(Telemetry(), 65535), 0.0)
    session.receive(packet(Telemetry(), 2), 0.0)  # 0 and 1 lost
    assert session.stats.seq_gaps == 2
    assert session.stats.telemetry == 2


def test_reopening_resets_the_sequence_reference():
    session = HostSession()
    session.opened(0.0)
    session.receive(packet(Version(), 100), 0.0)
    assert session.closed('gone') is True
    session.opened(1.0)
    session.receive(packet(Version(), 0), 1.0)
    assert session.stats.seq_gaps == 0


def test_undecodable_packet_is_counted_not_raised():
    session = HostSession()
    assert session.receive(Packet(0x80, 0, b'\x01\x02'), 0.0) is None
    assert session.stats.decode_errors == 1
    assert 'TELEMETRY payload is 2 bytes' in session.stats.last_decode_error


def test_host_sequence_numbers_increment_and_wrap():
    session = HostSession()
    session._tx_seq = 65535
    seqs = []
    for _ in range(2):
        frame = session.frame(Heartbeat())
        seqs.append(Deframer().feed(frame)[0].seq)
    assert seqs == [65535, 0]
