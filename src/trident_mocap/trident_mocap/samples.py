"""Read mocap and telemetry messages into arrays, for rclpy and rosbags messages alike.

Both rclpy messages and rosbags-deserialised messages expose the same field names, so the live
node and the bag reader share these (duck-typed; nothing here imports a message type).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Any

import numpy as np


class SampleError(ValueError):
    """A message cannot be used (inconsistent lengths, missing joints)."""


def stamp_seconds(stamp: Any) -> float:
    """Return a builtin_interfaces/Time as seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


@dataclass
class MarkerSample:
    """One labelled-marker frame."""

    frame: int
    stamp: float  # [s]
    names: tuple[str, ...]
    positions: np.ndarray  # (M, 3) as published (world frame, input units)
    visible: np.ndarray  # (M,) bool


def marker_sample(msg: Any) -> MarkerSample:
    """Convert a trident_msgs/MarkerSet.

    :raises SampleError: if names, positions and occluded differ in length.
    """
    names = tuple(msg.names)
    pos = np.array([(p.x, p.y, p.z) for p in msg.positions], dtype=float).reshape(-1, 3)
    occluded = np.asarray(list(msg.occluded), dtype=bool)
    if len(occluded) == 0 and len(names):
        occluded = np.zeros(len(names), dtype=bool)  # a publisher that leaves it empty
    if not len(names) == len(pos) == len(occluded):
        raise SampleError(f'MarkerSet frame {msg.frame_number}: {len(names)} names, '
                          f'{len(pos)} positions and {len(occluded)} occluded flags')
    return MarkerSample(int(msg.frame_number), stamp_seconds(msg.header.stamp), names, pos,
                        ~occluded)


def stack_markers(samples: Sequence[MarkerSample]
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Stack marker frames into (frames, stamps, positions (N, M, 3), names).

    Labels are the union over the frames, in first-seen order; a label absent from a frame
    (or occluded in it) is NaN there.
    """
    names: list[str] = []
    index: dict[str, int] = {}
    for s in samples:
        for name in s.names:
            if name not in index:
                index[name] = len(names)
                names.append(name)
    pos = np.full((len(samples), len(names), 3), np.nan)
    for i, s in enumerate(samples):
        cols = [index[n] for n in s.names]
        p = s.positions.copy()
        p[~s.visible] = np.nan
        pos[i, cols] = p
    frames = np.array([s.frame for s in samples], dtype=np.int64)
    stamps = np.array([s.stamp for s in samples], dtype=float)
    return frames, stamps, pos, names


def pose_sample(msg: Any) -> tuple[float, np.ndarray, np.ndarray]:
    """Return (stamp [s], position (3,), quaternion (4,) x y z w) of a Pose/TransformStamped."""
    if hasattr(msg, 'transform'):
        p, q = msg.transform.translation, msg.transform.rotation
    else:
        p, q = msg.pose.position, msg.pose.orientation
    return (stamp_seconds(msg.header.stamp), np.array([p.x, p.y, p.z], dtype=float),
            np.array([q.x, q.y, q.z, q.w], dtype=float))


def frames_from_stamps(stamps: np.ndarray, rate: float, t0: float | None = None) -> np.ndarray:
    """Return frame numbers for inputs without them: round((stamp - t0) * rate)."""
    s = np.asarray(stamps, dtype=float)
    base = float(s.min()) if t0 is None and len(s) else (t0 or 0.0)
    return np.round((s - base) * rate).astype(np.int64)


def heading_from_quat(q: np.ndarray) -> np.ndarray:
    """Return the rotation angle about z [rad] of (N, 4) quaternions (x y z w) about z."""
    q = np.atleast_2d(q)
    return 2.0 * np.arctan2(q[:, 2], q[:, 3])


def joint_sample(msg: Any, joints: Sequence[str]
                 ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray | None]:
    """Return (stamp, gamma (2,), gamma_dot (2,), effort (2,) or None) of a JointState.

    :raises SampleError: if a joint is missing or a field is too short.
    """
    names = list(msg.name)
    try:
        idx = [names.index(j) for j in joints]
    except ValueError:
        raise SampleError(f'JointState names {names} lack {list(joints)}') from None
    pos, vel, eff = list(msg.position), list(msg.velocity), list(msg.effort)
    if len(pos) < len(names) or len(vel) < len(names):
        raise SampleError(f'JointState has {len(names)} names but {len(pos)} positions and '
                          f'{len(vel)} velocities')
    effort = np.array([eff[i] for i in idx]) if len(eff) >= len(names) else None
    return (stamp_seconds(msg.header.stamp), np.array([pos[i] for i in idx]),
            np.array([vel[i] for i in idx]), effort)


def motor_sample(msg: Any) -> tuple[float, np.ndarray]:
    """Return (stamp, current (2,) [A]) of a trident_msgs/MotorState."""
    cur = np.asarray(list(msg.current), dtype=float)
    if len(cur) != 2 or not np.isfinite(cur).all():
        cur = np.full(2, math.nan)
    return stamp_seconds(msg.header.stamp), cur


@dataclass
class TelemetryChunk:
    """The samples of one trident_msgs/TelemetryBatch as arrays."""

    t: np.ndarray  # (N,) [s]
    gamma: np.ndarray  # (N, 2) [rad]
    gamma_dot: np.ndarray  # (N, 2) [rad/s]
    effort: np.ndarray  # (N, 2) [N*m], NaN where the batch has none
    current: np.ndarray  # (N, 2) [A], NaN where the batch has none


def telemetry_chunk(msg: Any) -> TelemetryChunk:
    """Convert a trident_msgs/TelemetryBatch (docs/contract.md#batches).

    :raises SampleError: if the joint arrays do not hold two values per sample.
    """
    t = np.array([stamp_seconds(s) for s in msg.stamps], dtype=float)
    n = len(t)

    def pairs(values: Any, name: str, required: bool) -> np.ndarray:
        a = np.asarray(values, dtype=float)
        if len(a) == 2 * n:
            return a.reshape(n, 2)
        if required or len(a):
            raise SampleError(f'TelemetryBatch: {len(a)} {name} values for {n} samples '
                              '(expected 2 per sample)')
        return np.full((n, 2), math.nan)
    return TelemetryChunk(t, pairs(msg.position, 'position', True),
                          pairs(msg.velocity, 'velocity', True),
                          pairs(msg.effort, 'effort', False), pairs(msg.current, 'current', False))
