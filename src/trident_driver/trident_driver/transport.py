"""Serial transport: a reader thread that deframes, and reopens the port with backoff.

The thread never touches protocol state: it posts :class:`PortEvent` objects to a queue and
calls ``notify`` (e.g. an rclpy guard condition's ``trigger``), so the executor never blocks on
I/O. Writes come from the caller's thread and are bounded by a write timeout.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import enum
import glob
import math
import os
import queue
import select
import threading
import time

import serial

from trident_driver.framing import Deframer, Packet

GLOB_CHARS = frozenset('*?[')


class TransportError(OSError):
    """The serial port is absent, unusable, or a write failed."""


class PortEventKind(enum.Enum):
    """What a :class:`PortEvent` reports."""

    OPENED = 'opened'
    PACKETS = 'packets'
    CLOSED = 'closed'  # an open port failed or was closed
    ABSENT = 'absent'  # opening failed (reported once per distinct reason)
    HANDLER_ERROR = 'handler_error'  # on_packets raised; ``packets`` holds the batch


@dataclass(frozen=True)
class PortEvent:
    """One event from the reader thread; ``time`` is ``time.monotonic()`` at the read."""

    kind: PortEventKind
    time: float
    path: str = ''
    reason: str = ''
    packets: list[Packet] = field(default_factory=list)


def resolve_port(spec: str) -> str:
    """Return the device path for ``spec``: a path, or a glob whose first match (sorted) wins.

    :raises TransportError: if nothing matches or the path does not exist.
    """
    if GLOB_CHARS & set(spec):
        matches = sorted(glob.glob(spec))
        if not matches:
            raise TransportError(f'no serial port matches {spec!r}')
        return matches[0]
    if not os.path.exists(spec):
        raise TransportError(f'serial port {spec} does not exist')
    return spec


UDEV_RULE = 'src/trident_driver/udev/49-trident.rules'  # the package README, "Serial ports"


def absent_hint(spec: str, reason: str) -> str:
    """Return ``reason`` (the port cannot be opened) with what to check for the robot's port.

    ``/dev/trident`` (and any /dev/serial/by-id glob) exists only with the Teensy plugged in and
    the udev rule installed; the text names the port and the rule, so a first run on a laptop
    without the rule says what to do instead of retrying in silence.
    """
    if 'does not exist' not in reason and 'no serial port matches' not in reason:
        return reason
    return (f'{reason}: is the Teensy plugged in (USB Type: Serial)? {spec} needs the udev rule '
            f'{UDEV_RULE} (sudo install -m 644 {UDEV_RULE} /etc/udev/rules.d/, then udevadm '
            'trigger), or give the port by hand: port:=/dev/ttyACM0')


class SerialTransport:
    """Own one serial port: open, read, deframe, reopen with exponential backoff."""

    def __init__(self, spec: str, notify: Callable[[], None], *, baudrate: int = 115200,
                 backoff_min: float = 0.05, backoff_max: float = 0.5,
                 read_timeout: float = 0.05, write_timeout: float = 0.05,
                 on_packets: Callable[[list[Packet], float], None] | None = None,
                 priority: int = 0, read_interval: float = 0.0) -> None:
        self.spec = spec
        self.baudrate = baudrate
        self.backoff_min = backoff_min  # [s]
        self.backoff_max = backoff_max  # [s]
        self.read_timeout = read_timeout  # [s]
        self.write_timeout = write_timeout  # [s]
        self.events: queue.SimpleQueue[PortEvent] = queue.SimpleQueue()
        self.deframer = Deframer()
        self.path = ''
        self.opens = 0
        self.write_errors = 0
        self.handler_errors = 0  # on_packets calls that raised (the reader went on)
        self._notify = notify
        # Called in the reader thread instead of posting PACKETS events (the node's fast path).
        self._on_packets = on_packets
        self.priority = priority  # SCHED_FIFO priority of the reader thread, 0 = normal
        # [s] shortest time between two reads: frames arriving sooner wait and come in one
        # read (2 ms: a 1 kHz stream wakes the thread half as often; 0: each read at once)
        self.read_interval = read_interval
        self.priority_status = 'normal'
        self._serial: serial.Serial | None = None
        self._lock = threading.Lock()
        self._broken = ''
        self._cut_frame = False  # a timed-out write left a partial frame on the wire
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name='trident-serial', daemon=True)

    def start(self) -> None:
        """Start the reader thread."""
        self._thread.start()

    def stop(self, timeout: float = 1.0) -> None:
        """Stop the reader thread and close the port."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout)
        self._close()

    @property
    def is_open(self) -> bool:
        """Return True while the port is open."""
        return self._serial is not None

    def write(self, data: bytes, timeout: float | None = None) -> None:
        """Write ``data`` to the open port within ``timeout`` (default: the write timeout).

        ``timeout=0`` never waits: the reader thread's heartbeat must not block reading.

        A timeout (the device is not reading) is not a disconnect: the port stays open and the
        next write starts with a delimiter if a frame was cut. Serial.write is not used because
        it reports a timeout even after a complete write when the thread was descheduled.

        :raises TransportError: if the port is not open, the write fails or times out.
        """
        if not self._lock.acquire(blocking=timeout != 0.0):
            raise TransportError(f'write to {self.path} skipped: another write is waiting')
        try:
            self._write_locked(data, timeout)
        finally:
            self._lock.release()

    def _write_locked(self, data: bytes, timeout: float | None) -> None:
        port = self._serial
        if port is None:
            raise TransportError('serial port not open')
        if self._cut_frame:
            data = b'\x00' + data
        view = memoryview(data)
        deadline = time.monotonic() + (self.write_timeout if timeout is None else timeout)
        while view:
            try:
                view = view[os.write(port.fd, view):]
            except BlockingIOError:
                pass
            except OSError as err:
                self.write_errors += 1
                self._broken = f'write failed: {err}'
                raise TransportError(f'write to {self.path} failed: {err}') from None
            left = deadline - time.monotonic()
            if view and left <= 0.0:
                self.write_errors += 1
                self._cut_frame = len(view) < len(data)
                raise TransportError(f'write to {self.path} timed out '
                                     f'({len(data) - len(view)}/{len(data)} bytes)')
            if view:
                select.select([], [port.fd], [], left)
        self._cut_frame = False

    def _post(self, event: PortEvent) -> None:
        self.events.put(event)
        self._notify()

    def _set_priority(self) -> None:
        """Make this (the reader) thread SCHED_FIFO if asked; needs CAP_SYS_NICE or rtprio."""
        if self.priority <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
        except OSError as err:
            self.priority_status = f'normal (SCHED_FIFO {self.priority} refused: {err})'
        else:
            self.priority_status = f'SCHED_FIFO {self.priority}'

    def _run(self) -> None:
        self._set_priority()
        backoff = self.backoff_min
        last_absent = ''
        while not self._stop.is_set():
            try:
                path = resolve_port(self.spec)
                port = serial.Serial(path, self.baudrate, timeout=self.read_timeout,
                                     write_timeout=self.write_timeout, exclusive=True)
            except (TransportError, serial.SerialException, OSError, ValueError) as err:
                reason = str(err)
                if reason != last_absent:
                    last_absent = reason
                    self._post(PortEvent(PortEventKind.ABSENT, time.monotonic(), reason=reason))
                self._stop.wait(backoff)
                backoff = min(backoff * 2.0, self.backoff_max)
                continue
            backoff, last_absent = self.backoff_min, ''
            with self._lock:
                self._serial, self.path, self._broken, self._cut_frame = port, path, '', False
            self.opens += 1
            self.deframer.reset()
            self._post(PortEvent(PortEventKind.OPENED, time.monotonic(), path=path))
            reason = self._read_loop(port)
            self._close()
            self._post(PortEvent(PortEventKind.CLOSED, time.monotonic(), path=path,
                                 reason=reason))

    def _read_loop(self, port: serial.Serial) -> str:
        read_at = -math.inf
        while not self._stop.is_set():
            if self._broken:
                return self._broken
            if self.read_interval > 0.0:
                pause = read_at + self.read_interval - time.monotonic()
                if pause > 0.0:
                    time.sleep(pause)
            # select + os.read on the descriptor: one wake-up and two syscalls per burst,
            # cheaper than Serial.read at 1 kHz (pyserial still opens and configures the port).
            try:
                if not select.select([port.fd], [], [], self.read_timeout)[0]:
                    continue
                data = os.read(port.fd, 4096)
                read_at = time.monotonic()  # the arrival time of every packet in ``data``
            except (OSError, ValueError) as err:
                return f'{self.path}: {err}'
            if not data:
                return f'{self.path}: device reports readiness to read but returned no data'
            packets = self.deframer.feed(data)
            if not packets:
                continue
            if self._on_packets is not None:
                self._deliver(packets, read_at)
            else:
                self._post(PortEvent(PortEventKind.PACKETS, read_at, packets=packets))
        return 'transport stopped'

    def _deliver(self, packets: list[Packet], read_at: float) -> None:
        """Hand ``packets`` to ``on_packets``; what it raises is reported, not fatal.

        This thread is the only reader of the port: if it died, the node would go on
        heartbeating into a port nobody reads. So this is the one place that catches any
        exception: the callback is foreign code, and the error goes to the executor.
        """
        assert self._on_packets is not None
        try:
            self._on_packets(packets, read_at)
        except Exception as err:  # noqa: BLE001 - the reader must outlive any handler bug
            self.handler_errors += 1
            self._post(PortEvent(PortEventKind.HANDLER_ERROR, time.monotonic(), path=self.path,
                                 reason=f'{type(err).__name__}: {err}', packets=packets))

    def _close(self) -> None:
        with self._lock:
            port, self._serial = self._serial, None
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass  # the device is already gone; nothing left to release
