"""A short, time-ordered history of head poses, looked up by stamp (pure core).

Head poses reach the gait node late, in bursts and sometimes out of order (Vicon processing,
a loaded laptop, a stalled mocap node). A pulse is measured from the poses whose *stamps* bracket
it, so the history is kept sorted by stamp whatever order the poses arrive in.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass
import math


@dataclass(frozen=True, order=True)
class StampedPoint:
    """A head position [m] in the wall frame at stamp ``t`` [s] of the backend's clock."""

    t: float
    x: float
    y: float

    @property
    def xy(self) -> tuple[float, float]:
        """Return (x, y) [m]."""
        return self.x, self.y


class PoseHistory:
    """Head positions sorted by stamp, pruned to ``horizon`` seconds behind the newest."""

    def __init__(self, horizon: float = 30.0) -> None:
        if not (math.isfinite(horizon) and horizon > 0.0):
            raise ValueError(f'pose history horizon {horizon} s must be a positive number')
        self.horizon = horizon
        self._points: list[StampedPoint] = []
        self._stamps: list[float] = []

    def __len__(self) -> int:
        return len(self._points)

    def add(self, t: float, x: float, y: float) -> bool:
        """Insert a pose by its stamp; return False (and keep nothing) for a non-finite one."""
        if not all(math.isfinite(v) for v in (t, x, y)):
            return False
        i = bisect.bisect_right(self._stamps, t)
        if i and self._stamps[i - 1] == t:
            self._points[i - 1] = StampedPoint(t, x, y)  # a repeated stamp: the newer wins
        else:
            self._stamps.insert(i, t)
            self._points.insert(i, StampedPoint(t, x, y))
        cut = bisect.bisect_left(self._stamps, self._stamps[-1] - self.horizon)
        if cut:
            del self._stamps[:cut], self._points[:cut]
        return True

    def clear(self) -> None:
        """Forget every pose."""
        self._points.clear()
        self._stamps.clear()

    @property
    def newest(self) -> StampedPoint | None:
        """Return the pose with the latest stamp."""
        return self._points[-1] if self._points else None

    def at_or_before(self, t: float) -> StampedPoint | None:
        """Return the latest pose stamped at or before ``t``."""
        i = bisect.bisect_right(self._stamps, t)
        return self._points[i - 1] if i else None

    def at_or_after(self, t: float) -> StampedPoint | None:
        """Return the earliest pose stamped at or after ``t``."""
        i = bisect.bisect_left(self._stamps, t)
        return self._points[i] if i < len(self._points) else None

    def age(self, now: float) -> float:
        """Return how old the newest pose is at ``now`` [s] (inf without poses)."""
        newest = self.newest
        return math.inf if newest is None else now - newest.t
