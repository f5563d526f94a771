"""What both backends publish beside their per-sample telemetry (docs/contract.md#batches).

* :class:`TelemetryBatcher` gathers the samples that go out one by one on ``joint_states`` and
  ``trident/motor_state`` into one ``TelemetryBatch`` per batch, for consumers that need every
  sample but not a wake-up for each (mocap_node's motor work, the state publisher's TF).
* :class:`BackendStatePublisher` publishes ``trident/backend_state`` (latched) when the state
  changes and as a heartbeat, so a control node reads enabled / estop from a 2 Hz topic instead
  of 200-1000 Hz telemetry.

Every rclpy delivery costs a reader 0.3-0.5 ms of CPU whatever its callback does; the cost of
the stack is set by how many messages reach how many Python processes.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import time

from builtin_interfaces.msg import Time
from rclpy.node import Node

from trident_common import names
from trident_common_ros import qos
from trident_msgs.msg import BackendState, TelemetryBatch

BATCH_PERIOD = 0.05  # [s] of sample stamps per TelemetryBatch (20 Hz at real time)


class TelemetryBatcher:
    """Collect telemetry samples; :meth:`take` returns them as one ``TelemetryBatch``."""

    __slots__ = ('_stamps', '_position', '_velocity', '_effort', '_current', '_duty',
                 '_voltage', 'first_ns')

    def __init__(self) -> None:
        self._reset()

    def _reset(self) -> None:
        self._stamps: list[int] = []  # [ns]
        self._position: list[float] = []
        self._velocity: list[float] = []
        self._effort: list[float] = []
        self._current: list[float] = []
        self._duty: list[float] = []
        self._voltage: list[float] = []
        self.first_ns: int | None = None  # stamp of the oldest sample held [ns]

    def __len__(self) -> int:
        return len(self._stamps)

    def add(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float],
            effort: Sequence[float], current: Sequence[float], duty: Sequence[float],
            bus_voltage: float) -> None:
        """Append one sample stamped ``stamp_ns`` [ns] (two joints, two motors)."""
        if self.first_ns is None:
            self.first_ns = stamp_ns
        self._stamps.append(stamp_ns)
        self._position.extend(position)
        self._velocity.extend(velocity)
        self._effort.extend(effort)
        self._current.extend(current)
        self._duty.extend(duty)
        self._voltage.append(bus_voltage)

    def due(self, stamp_ns: int, period: float = BATCH_PERIOD) -> bool:
        """Return True once the samples held span ``period`` seconds up to ``stamp_ns``."""
        return self.first_ns is not None and stamp_ns - self.first_ns >= period * 1e9

    def take(self) -> TelemetryBatch | None:
        """Return the samples held as a message (None when there are none), and forget them."""
        if not self._stamps:
            return None
        stamps = [Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
                  for ns in self._stamps]
        msg = TelemetryBatch(stamps=stamps, position=self._position,
                             velocity=self._velocity, effort=self._effort,
                             current=self._current, duty=self._duty,
                             bus_voltage=self._voltage)
        msg.header.stamp = stamps[-1]
        self._reset()
        return msg


@dataclass(frozen=True)
class BackendStatus:
    """What ``trident/backend_state`` carries, without its stamp."""

    enabled: bool
    estop: bool
    ready: bool
    state: str
    bus_voltage: float = 0.0


class BackendStatePublisher:
    """Publish the backend's state on change and every ``BackendState.HEARTBEAT_PERIOD``.

    The heartbeat runs in wall time (monotonic), so a reader tells a silent backend from a quiet
    one whatever the simulated clock does; bus voltage alone does not count as a change (it
    drifts every sample).
    """

    def __init__(self, node: Node, publisher: object | None = None) -> None:
        self._pub = publisher if publisher is not None else node.create_publisher(
            BackendState, names.BACKEND_STATE, qos.LATCHED)
        self._last: BackendStatus | None = None
        self._sent = -float('inf')  # [s] monotonic

    @property
    def publisher(self) -> object:
        """Return the underlying publisher (a lifecycle node destroys it on cleanup)."""
        return self._pub

    def update(self, status: BackendStatus, stamp: Time, force: bool = False) -> bool:
        """Publish ``status`` if it changed, the heartbeat is due, or ``force``; True if sent."""
        now = time.monotonic()
        last = self._last
        changed = last is None or (status.enabled, status.estop, status.ready, status.state) != (
            last.enabled, last.estop, last.ready, last.state)
        if not (changed or force or now - self._sent >= BackendState.HEARTBEAT_PERIOD):
            return False
        msg = BackendState(enabled=status.enabled, estop=status.estop, ready=status.ready,
                           state=status.state, bus_voltage=float(status.bus_voltage))
        msg.header.stamp = stamp
        self._pub.publish(msg)
        self._last, self._sent = status, now
        return True
