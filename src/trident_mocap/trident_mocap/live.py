"""Incremental jump analysis for the live node (pure Python core).

The analyzer keeps a buffer of head samples and telemetry, re-runs :func:`detect_jumps` on it
and reports each jump once. Because ``detect_jumps`` only reports a jump whose data is final, the
jumps match a single run over the whole recording (the bag/CSV path).
"""
from __future__ import annotations

import math

import numpy as np

from trident_mocap.markers import HeadTrack, build_track
from trident_mocap.metrics import JumpRecord, MetricsParams, Telemetry, detect_jumps

# Frames kept before the last reported apex, so the holds next to it are rebuilt exactly.
_KEEP_BEFORE_APEX = 40
# A frame number this far from the last one means the mocap restarted its count: start over.
RESTART_FRAMES = 6000  # [frames] 60 s at 100 Hz


class _Samples:
    """Column buffers of timestamped samples, appended in chunks."""

    def __init__(self) -> None:
        self.chunks: list[tuple[np.ndarray, ...]] = []

    def append(self, *columns: np.ndarray) -> None:
        self.chunks.append(tuple(np.asarray(c, dtype=float) for c in columns))

    def columns(self) -> list[np.ndarray]:
        if not self.chunks:
            return []
        if len(self.chunks) > 1:
            self.chunks = [tuple(np.concatenate(c) for c in zip(*self.chunks, strict=True))]
        return list(self.chunks[0])

    def keep(self, mask: np.ndarray) -> None:
        cols = self.columns()
        if cols:
            self.chunks = [tuple(c[mask] for c in cols)]


class LiveAnalyzer:
    """Accumulate head samples and telemetry; report completed jumps once each."""

    def __init__(self, params: MetricsParams, max_gap: int, keep_time: float = 60.0) -> None:
        self.params = params
        self.max_gap = max_gap
        self.keep_time = keep_time  # [s] buffer length while no jump completes
        self.head = _Samples()  # frame, t, x, y, heading
        self.joints = _Samples()  # t, gamma1, gamma2, gdot1, gdot2, effort1, effort2
        self.motors = _Samples()  # t, i1, i2
        self.count = 0
        self.restarts = 0  # frame-number discontinuities seen
        self.last_frame: int | None = None
        self.last_apex_frame: int | None = None
        self.last_attach: float | None = None
        self.track: HeadTrack | None = None
        self._fresh = False  # head samples came in since the last detection

    def add_head(self, frames: np.ndarray, times: np.ndarray, xy: np.ndarray,
                 heading: np.ndarray) -> None:
        """Append head samples (frame numbers, times [s], (K, 2) [m], (K,) [rad]).

        A frame number more than ``RESTART_FRAMES`` away from the previous one (a restarted
        Vicon count) clears the buffer: the new frames start a new track.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        frames = np.asarray(frames, dtype=np.int64)
        if not len(frames):
            return
        self._fresh = True
        ref = frames[0] if self.last_frame is None else self.last_frame
        jumps = np.flatnonzero(np.abs(np.diff(np.concatenate([[ref], frames]))) > RESTART_FRAMES)
        if len(jumps):
            k = int(jumps[-1])
            self.head = _Samples()
            self.last_apex_frame = self.last_attach = None
            self.restarts += 1
            frames, times, xy, heading = frames[k:], np.asarray(times)[k:], xy[k:], np.asarray(
                heading)[k:]
        self.last_frame = int(frames[-1])
        self.head.append(frames, times, xy[:, 0], xy[:, 1], heading)

    def add_joints(self, t: float, gamma: np.ndarray, gamma_dot: np.ndarray,
                   effort: np.ndarray | None) -> None:
        """Append one joint sample (angles [rad], speeds [rad/s], torques [N*m] or None)."""
        e = (math.nan, math.nan) if effort is None or len(effort) < 2 else effort
        self.joints.append([t], [gamma[0]], [gamma[1]], [gamma_dot[0]], [gamma_dot[1]],
                           [e[0]], [e[1]])

    def add_telemetry(self, t: np.ndarray, gamma: np.ndarray, gamma_dot: np.ndarray,
                      effort: np.ndarray, current: np.ndarray) -> None:
        """Append a batch of joint and motor samples (each (N, 2) but ``t``; NaN = unknown)."""
        if not len(t):
            return
        self.joints.append(t, gamma[:, 0], gamma[:, 1], gamma_dot[:, 0], gamma_dot[:, 1],
                           effort[:, 0], effort[:, 1])
        if np.isfinite(current).any():
            self.motors.append(t, current[:, 0], current[:, 1])

    def add_motors(self, t: float, current: np.ndarray) -> None:
        """Append one motor-current sample [A]."""
        self.motors.append([t], [current[0]], [current[1]])

    def telemetry(self) -> Telemetry | None:
        """Return the buffered telemetry, or None if no joint states arrived."""
        j = self.joints.columns()
        if not j or len(j[0]) < 2:
            return None
        m = self.motors.columns()
        effort = np.stack([j[5], j[6]], axis=1)
        return Telemetry.from_streams(
            j[0], np.stack([j[1], j[2]], axis=1), np.stack([j[3], j[4]], axis=1),
            torque=None if np.isnan(effort).all() else effort,
            current_t=m[0] if m else None,
            current=np.stack([m[1], m[2]], axis=1) if m else None)

    def update(self) -> list[JumpRecord]:
        """Re-run jump detection on the buffer; return the jumps not reported before."""
        cols = self.head.columns()
        if not cols or len(cols[0]) < self.params.hold_frames + 2:
            self._trim_telemetry_to(self.keep_time)  # no mocap: do not hoard telemetry
            return []
        if not self._fresh:
            return []  # a jump ends in the head track: nothing new there, nothing to find
        self._fresh = False
        frames, t, x, y, heading = cols
        self.track = build_track(frames.astype(np.int64), t, np.stack([x, y], axis=1), heading,
                                 self.max_gap)
        jumps = detect_jumps(self.track, self.params, self.telemetry(),
                             prev_attach_time=self.last_attach, first_index=self.count,
                             after_frame=self.last_apex_frame)
        if jumps:
            self.count += len(jumps)
            self.last_apex_frame = jumps[-1].apex_frame
            self.last_attach = jumps[-1].apex_time
        self._trim(frames, t)
        return jumps

    def _trim(self, frames: np.ndarray, t: np.ndarray) -> None:
        """Drop samples no longer needed; cut only at a measured frame (gap fill stays exact)."""
        measured = np.isfinite(self.track.xy[:, 0]) & self.track.measured
        limit = -math.inf
        if self.last_apex_frame is not None:
            limit = self.last_apex_frame - _KEEP_BEFORE_APEX
        limit = max(limit, self.track.frames[-1] - self.keep_time / max(self._dt(), 1e-6))
        ok = self.track.frames[measured & (self.track.frames <= limit)]
        if not len(ok):
            return
        cut = int(ok[-1])
        self.head.keep(frames >= cut)
        t_cut = float(self.track.t[cut - self.track.frames[0]]) - 1.0
        for buf in (self.joints, self.motors):
            cols = buf.columns()
            if cols:
                buf.keep(cols[0] >= t_cut)

    def _trim_telemetry_to(self, seconds: float) -> None:
        for buf in (self.joints, self.motors):
            cols = buf.columns()
            if cols and len(cols[0]):
                buf.keep(cols[0] >= cols[0][-1] - seconds)

    def _dt(self) -> float:
        t = self.track.t
        return float(np.median(np.diff(t))) if len(t) > 1 else 0.01
