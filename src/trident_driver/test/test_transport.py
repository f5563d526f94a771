from __future__ import annotations

import os
import queue
import select
import threading
import time
import tty

import pytest

from trident_driver.framing import Packet, encode_frame
from trident_driver.transport import PortEventKind, SerialTransport, TransportError, resolve_port


class Pty:
    """A real pseudo-terminal with a stable symlink, like the emulator's."""

    def __init__(self, link):
        self.link = link
        self.open()

    def open(self):
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.symlink(os.ttyname(self.slave), self.link)

    def close(self):
        os.unlink(self.link)
        os.close(self.master)
        os.close(self.slave)


def read_master(fd, count, timeout=5.0):
    """Read ``count`` bytes from the pty master, waiting on select (the tty layer is async)."""
    data = b''
    deadline = time.monotonic() + timeout
    while len(data) < count:
        left = deadline - time.monotonic()
        assert left > 0, f'got {data!r} of {count} bytes within {timeout} s'
        if select.select([fd], [], [], left)[0]:
            data += os.read(fd, count - len(data))
    return data


def wait_event(transport, kind, timeout=3.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            event = transport.events.get(timeout=0.05)
        except queue.Empty:
            continue
        if event.kind is kind:
            return event
    raise AssertionError(f'no {kind} within {timeout} s')


def test_glob_resolves_to_the_first_sorted_match(tmp_path):
    for name in ('usb-Teensy_B', 'usb-Teensy_A', 'usb-Other'):
        (tmp_path / name).touch()
    assert resolve_port(str(tmp_path / '*Teensy*')) == str(tmp_path / 'usb-Teensy_A')


def test_missing_port_is_a_clear_error(tmp_path):
    with pytest.raises(TransportError, match='no serial port matches'):
        resolve_port(str(tmp_path / '*Teensy*'))
    with pytest.raises(TransportError, match='does not exist'):
        resolve_port(str(tmp_path / 'ttyACM9'))


def test_reader_thread_delivers_packets_from_a_real_pty(tmp_path):
    pty = Pty(str(tmp_path / 'teensy'))
    woken = threading.Event()
    transport = SerialTransport(str(tmp_path / 'tee*'), woken.set)
    transport.start()
    try:
        assert wait_event(transport, PortEventKind.OPENED).path == pty.link
        assert woken.is_set()
        packets = [Packet(0x82, i, bytes(6)) for i in range(3)]
        data = b'garbage' + b'\x00' + b''.join(encode_frame(p) for p in packets)
        for i in range(0, len(data), 5):  # fragmented writes
            os.write(pty.master, data[i:i + 5])
        got = []
        while len(got) < 3:
            got += wait_event(transport, PortEventKind.PACKETS).packets
        assert got == packets
        assert transport.deframer.stats.errors == 1
        transport.write(b'\x01\x02\x00')
        assert os.read(pty.master, 16) == b'\x01\x02\x00'
    finally:
        transport.stop()
        pty.close()


def test_vanished_port_is_reported_and_reopened_when_it_returns(tmp_path):
    link = str(tmp_path / 'teensy')
    transport = SerialTransport(link, lambda: None, backoff_max=0.2)
    transport.start()
    try:
        assert 'does not exist' in wait_event(transport, PortEventKind.ABSENT).reason
        pty = Pty(link)
        wait_event(transport, PortEventKind.OPENED)
        pty.close()
        assert wait_event(transport, PortEventKind.CLOSED).reason
        with pytest.raises(TransportError, match='not open'):
            transport.write(b'\x00')
        start = time.monotonic()
        pty = Pty(link)
        wait_event(transport, PortEventKind.OPENED)
        assert time.monotonic() - start < 0.5
        pty.close()
    finally:
        transport.stop()


def test_write_timeout_keeps_the_port_open_and_the_next_frame_starts_clean(tmp_path):
    pty = Pty(str(tmp_path / 'teensy'))
    transport = SerialTransport(pty.link, lambda: None, write_timeout=0.05)
    transport.start()
    try:
        wait_event(transport, PortEventKind.OPENED)
        with pytest.raises(TransportError, match='timed out'):
            transport.write(b'\x01' * 1_000_000)  # nobody reads the master side
        assert transport.is_open and transport.write_errors == 1
        os.set_blocking(pty.master, False)
        while True:  # drain what got through, to make room for the next frame
            try:
                os.read(pty.master, 65536)
            except BlockingIOError:
                break
        transport.write(b'\x02\x00')
        # The tty layer delivers asynchronously: the tail of the cut frame may still come
        # ahead of the delimiter that ends it and the next frame.
        data = b''
        while not data.endswith(b'\x02\x00'):
            data += read_master(pty.master, 1)
        assert data[-3:] == b'\x00\x02\x00' and set(data[:-3]) <= {0x01}, data[-16:]
    finally:
        transport.stop()
        pty.close()


def sched_fifo_allowed() -> OSError | None:
    """Try SCHED_FIFO 1 in a scratch thread: None if this process may, else the refusal."""
    outcome: list[OSError | None] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        except OSError as err:
            outcome.append(err)
        else:
            outcome.append(None)

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return outcome[0]


def test_reader_priority_is_applied_or_the_refusal_reported(tmp_path):
    refusal = sched_fifo_allowed()  # what this machine allows decides the one right answer
    pty = Pty(str(tmp_path / 'teensy'))
    transport = SerialTransport(pty.link, lambda: None, priority=1)
    transport.start()
    try:
        wait_event(transport, PortEventKind.OPENED)
        if refusal is None:
            assert transport.priority_status == 'SCHED_FIFO 1'
            tid = transport._thread.native_id
            assert os.sched_getscheduler(tid) == os.SCHED_FIFO
            assert os.sched_getparam(tid).sched_priority == 1
        else:
            assert transport.priority_status == f'normal (SCHED_FIFO 1 refused: {refusal})'
    finally:
        transport.stop()
        pty.close()


def test_a_raising_packet_handler_is_reported_and_the_reader_goes_on(tmp_path):
    pty = Pty(str(tmp_path / 'teensy'))
    delivered: list[Packet] = []

    def on_packets(packets: list[Packet], _now: float) -> None:
        if not delivered:
            delivered.extend(packets)
            raise RuntimeError('injected handler bug')
        delivered.extend(packets)

    transport = SerialTransport(pty.link, lambda: None, on_packets=on_packets)
    transport.start()
    try:
        wait_event(transport, PortEventKind.OPENED)
        os.write(pty.master, encode_frame(Packet(0x80, 1, b'\x01')))
        failure = wait_event(transport, PortEventKind.HANDLER_ERROR)
        assert failure.reason == 'RuntimeError: injected handler bug'
        assert failure.packets == [Packet(0x80, 1, b'\x01')]
        os.write(pty.master, encode_frame(Packet(0x80, 2, b'\x02')))
        deadline = time.monotonic() + 3.0
        while len(delivered) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert delivered == [Packet(0x80, 1, b'\x01'), Packet(0x80, 2, b'\x02')]
        assert transport.handler_errors == 1
    finally:
        transport.stop()
        pty.close()


def test_reads_are_read_interval_apart_and_every_frame_arrives_in_order(tmp_path):
    pty = Pty(str(tmp_path / 'teensy'))
    reads: list[tuple[float, list[Packet]]] = []
    transport = SerialTransport(pty.link, lambda: None, read_interval=0.02,
                                on_packets=lambda packets, now: reads.append((now, packets)))
    transport.start()
    try:
        wait_event(transport, PortEventKind.OPENED)
        sent = [Packet(0x80, seq, bytes([seq])) for seq in range(50)]
        for packet in sent:  # a 500 Hz stream: about ten frames per read
            os.write(pty.master, encode_frame(packet))
            time.sleep(0.002)
        deadline = time.monotonic() + 5.0
        while sum(len(p) for _, p in reads) < len(sent) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert [p for _, batch in reads for p in batch] == sent
        gaps = [b - a for (a, _), (b, _) in zip(reads, reads[1:], strict=False)]
        assert min(gaps) >= 0.02, gaps  # the pause comes before the read: never sooner
        assert len(reads) < len(sent) / 2  # batched (a starved reader only batches more)
    finally:
        transport.stop()
        pty.close()


def test_a_missing_robot_port_is_explained_with_the_udev_rule():
    from trident_driver.transport import absent_hint

    text = absent_hint('/dev/trident', 'serial port /dev/trident does not exist')
    assert text.startswith('serial port /dev/trident does not exist: is the Teensy plugged in')
    assert 'src/trident_driver/udev/49-trident.rules' in text and 'port:=/dev/ttyACM0' in text
    assert absent_hint('/dev/trident', 'permission denied') == 'permission denied'
