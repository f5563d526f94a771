"""Recording core: topic selection and the writer thread fed from the subscriptions (no rclpy)."""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import datetime
import fnmatch
import pathlib
import queue
import threading

from rosbags.interfaces import Connection, Qos

from trident_bringup.bagtypes import BagTypeError, make_typestore, message_definition
from trident_bringup.bagwriter import CHUNK_PERIOD, BagWriteError, BagWriter, SplitPolicy
from trident_common import names


class RecordError(RuntimeError):
    """The recording cannot go on (bag not writable, writer thread failed)."""


@dataclass(frozen=True)
class TopicFilter:
    """Which topics to record: explicit names/globs, everything, or the Trident default set."""

    patterns: tuple[str, ...] = ()
    all_topics: bool = False
    namespace: str = '/'  # the recorder's: the default set is the robot's in this namespace

    def matches(self, topic: str) -> bool:
        """Return whether ``topic`` is to be recorded (hidden topics never are)."""
        if any(part.startswith('_') for part in topic.split('/')):
            return False  # actions' and services' internals, as `ros2 bag record` skips them
        if self.all_topics:
            return True
        if self.patterns:
            # relative patterns (the names of trident_common.names) in the recorder's namespace
            return any(fnmatch.fnmatchcase(topic, names.absolute(p, self.namespace))
                       for p in self.patterns)
        ns = self.namespace
        if topic in {names.absolute(t, ns) for t in names.RECORD_EXCLUDED}:
            return False
        return (topic in {names.absolute(t, ns) for t in names.RECORD_TOPICS}
                or topic.startswith(tuple(names.absolute(p, ns) for p in names.RECORD_PREFIXES)))


def default_bag_name(now: datetime.datetime | None = None) -> str:
    """Return rosbag2's default bag folder name, ``rosbag2_YYYY_MM_DD-HH_MM_SS``."""
    now = now or datetime.datetime.now()
    return now.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')


_ADD, _MSG, _STOP = 0, 1, 2


class RecordSession:
    """Own a bag and the writer thread; ``put`` is the only hot-path call (a queue put)."""

    def __init__(self, path: str | pathlib.Path, split: SplitPolicy = SplitPolicy(),
                 chunk_period: float = CHUNK_PERIOD,
                 on_idle: Callable[[int], None] | None = None) -> None:
        """Create the bag and start the writer thread.

        :param on_idle: called from the writer thread with the count of messages written when
            the stream has paused for ``chunk_period`` and everything written so far is in
            closed, flushed chunks (once per pause).
        """
        self.path = pathlib.Path(path)
        self._on_idle = on_idle
        try:
            self._bag = BagWriter(self.path, make_typestore(), split=split,
                                  chunk_period=chunk_period)
        except BagWriteError as exc:
            raise RecordError(f'cannot create bag: {exc}') from None
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._connections: dict[int, Connection] = {}
        self._next_id = 0
        self.written = 0
        self.error: str | None = None
        self._thread = threading.Thread(target=self._run, name='bag-writer', daemon=True)
        self._thread.start()

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos]) -> int:
        """Queue a new topic; return the handle to pass to :meth:`put`.

        :raises RecordError: when the type has no known definition (nothing is queued).
        """
        try:
            msgdef, rihs01 = message_definition(self._bag.typestore, msgtype)
        except BagTypeError as exc:
            raise RecordError(f'{topic}: {exc}') from None
        handle = self._next_id
        self._next_id += 1
        self._queue.put((_ADD, handle, (topic, msgtype, tuple(qos), msgdef, rihs01)))
        return handle

    def put(self, handle: int, timestamp: int, data: bytes) -> None:
        """Hand one serialised message with its receive time [ns] to the writer thread."""
        self._queue.put((_MSG, handle, (timestamp, data)))

    def _run(self) -> None:
        get = self._queue.get
        bag = self._bag
        conns = self._connections
        reported = 0
        try:
            while True:
                try:
                    kind, handle, payload = get(timeout=bag.chunk_period)
                except queue.Empty:
                    bag.flush_chunk(force=True)
                    if self._on_idle is not None and self.written != reported:
                        reported = self.written
                        self._on_idle(reported)
                    continue
                if kind == _MSG:
                    bag.write(conns[handle], payload[0], payload[1])
                    self.written += 1
                    bag.flush_chunk()  # closes the chunk only when big or old enough
                elif kind == _ADD:
                    topic, msgtype, qos, msgdef, rihs01 = payload
                    conns[handle] = bag.add_topic(topic, msgtype, qos, msgdef=msgdef,
                                                  rihs01=rihs01)
                else:
                    break
            bag.close()
        except (BagWriteError, BagTypeError, OSError) as exc:
            self.error = f'bag writer stopped: {exc}'

    def close(self, timeout: float = 30.0) -> None:
        """Write everything queued, close the bag and its metadata."""
        self._queue.put((_STOP, 0, None))
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise RecordError(f'bag writer did not finish within {timeout} s')
        if self.error:
            raise RecordError(self.error)

    @property
    def files(self) -> list[str]:
        """Files of the bag so far."""
        return self._bag.files
