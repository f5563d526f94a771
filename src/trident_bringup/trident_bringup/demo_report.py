"""Demo outputs from a recorded bag: head path and jump plots, and a short summary (no rclpy)."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import math
import pathlib

import matplotlib

matplotlib.use('Agg')
from matplotlib.patches import Rectangle  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the Agg backend)
import numpy as np  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402

from trident_common import names  # noqa: E402
from trident_mocap.bagio import trident_typestore  # noqa: E402


@dataclass
class BagDigest:
    """What the demo needs from its bag: head path, live jump metrics, message counts."""

    head_t: np.ndarray  # [s] since the first head pose
    head_xy: np.ndarray  # (n, 2) [m], wall frame
    jumps: list[dict[str, float]] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    motors_enabled_at_end: bool | None = None


def read_digest(bag: str | pathlib.Path) -> BagDigest:
    """Read head poses, jump metrics, the last motor state and per-topic counts from ``bag``."""
    times, xy, jumps = [], [], []
    enabled = None
    with AnyReader([pathlib.Path(bag)], default_typestore=trident_typestore()) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        head, metrics = names.absolute(names.HEAD_POSE), names.absolute(names.JUMP_METRICS)
        wanted = {head, metrics, names.absolute(names.MOTOR_STATE)}
        conns = [c for c in reader.connections if c.topic in wanted]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == head:
                times.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
                xy.append((msg.pose.position.x, msg.pose.position.y))
            elif conn.topic == metrics:
                jumps.append({k: float(getattr(msg, k)) for k in (
                    'jump_index', 'direction', 'apex_rise', 'net_rise', 'lateral_displacement',
                    'slip', 'duration', 'motor_work', 'efficiency')})
            else:
                enabled = bool(msg.enabled)
    t = np.asarray(times, dtype=float)
    return BagDigest(head_t=t - t[0] if t.size else t,
                     head_xy=np.asarray(xy, dtype=float).reshape(-1, 2), jumps=jumps,
                     counts=counts, motors_enabled_at_end=enabled)


def plot_path(digest: BagDigest, goal: Sequence[float], obstacles: Sequence[Sequence[float]],
              tolerance: float, path: pathlib.Path,
              steps: Sequence[Sequence[Sequence[float]]] = ()) -> None:
    """Plot the head path [mm] with the goal, its tolerance and the obstacles.

    :param steps: per pulse (start, measured end, planned end) [m]: each pulse's measured step
        is drawn solid, its planned step dashed
    """
    fig, ax = plt.subplots(figsize=(5, 6))
    for x0, y0, x1, y1 in obstacles:
        ax.add_patch(Rectangle((x0 * 1e3, y0 * 1e3), (x1 - x0) * 1e3, (y1 - y0) * 1e3,
                               color='0.6', label='obstacle'))
    if digest.head_xy.size:
        ax.plot(digest.head_xy[:, 0] * 1e3, digest.head_xy[:, 1] * 1e3, lw=1.2, label='head')
        ax.plot(*(digest.head_xy[0] * 1e3), 'ko', label='start')
    for i, (start, measured, planned) in enumerate(steps):
        sx, sy = start[0] * 1e3, start[1] * 1e3
        ax.plot([sx, measured[0] * 1e3], [sy, measured[1] * 1e3], '-', color='tab:red', lw=1.0,
                marker='.', label='measured step' if i == 0 else None)
        if all(math.isfinite(v) for v in planned):
            ax.plot([sx, planned[0] * 1e3], [sy, planned[1] * 1e3], '--', color='tab:orange',
                    lw=1.0, marker='x', ms=4, label='planned step' if i == 0 else None)
    ax.add_patch(plt.Circle((goal[0] * 1e3, goal[1] * 1e3), tolerance * 1e3, fill=False,
                            color='tab:green', lw=1.5))
    ax.plot(goal[0] * 1e3, goal[1] * 1e3, 'g*', ms=12, label='goal')
    ax.set_xlabel('wall x [mm] (right)')
    ax.set_ylabel('wall y [mm] (up)')
    ax.set_aspect('equal')
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    ax.set_title('Head path (wall frame)')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_jumps(digest: BagDigest, path: pathlib.Path) -> None:
    """Plot each jump's apex rise, net rise and lateral displacement [mm]."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    idx = np.array([j['jump_index'] for j in digest.jumps])
    if idx.size:
        w = 0.28
        ax.bar(idx - w, [j['apex_rise'] * 1e3 for j in digest.jumps], w, label='apex rise')
        ax.bar(idx, [j['net_rise'] * 1e3 for j in digest.jumps], w, label='net rise')
        ax.bar(idx + w, [j['lateral_displacement'] * 1e3 for j in digest.jumps], w,
               label='lateral (+ right)')
        ax.legend(fontsize=8)
    ax.axhline(0.0, color='k', lw=0.6)
    ax.set_xlabel('jump')
    ax.set_ylabel('[mm]')
    ax.set_title('Per-jump displacement (live /trident/jump_metrics)')
    ax.grid(alpha=0.3, axis='y')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _fmt(value: float, scale: float = 1.0, digits: int = 1) -> str:
    return f'{value * scale:.{digits}f}' if math.isfinite(value) else '-'


def summary_text(digest: BagDigest, *, goal: Sequence[float],
                 obstacles: Sequence[Sequence[float]], steer_line: str, steer_code: int,
                 wall_time: float, real_time_factor: float) -> str:
    """Return the short Markdown summary of a demo run."""
    final = digest.head_xy[-1] if digest.head_xy.size else np.array([math.nan, math.nan])
    error = float(np.hypot(*(final - np.asarray(goal))))
    valid = [j for j in digest.jumps if math.isfinite(j['net_rise'])]
    mean_rise = float(np.mean([j['net_rise'] for j in valid])) if valid else math.nan
    lines = [
        '# Trident demo', '',
        f'- goal: ({goal[0]:.3f}, {goal[1]:.3f}) m (wall frame), obstacles: '
        + (', '.join(f'[{o[0]:.2f}, {o[1]:.2f}]-[{o[2]:.2f}, {o[3]:.2f}] m' for o in obstacles)
           or 'none'),
        f'- result: {"REACHED" if steer_code == 0 else f"NOT reached (steer exit {steer_code})"}',
        f'- {steer_line}',
        f'- last head pose in the bag (after the stop): ({final[0]:.3f}, {final[1]:.3f}) m, '
        f'{error * 1e3:.1f} mm from the goal',
        f'- jumps: {len(digest.jumps)}, mean net rise {_fmt(mean_rise, 1e3)} mm',
        f'- motors disabled at the end: '
        f'{"yes" if digest.motors_enabled_at_end is False else "NO"}',
        f'- wall time {wall_time:.1f} s, sim real_time_factor {real_time_factor:g}', '',
        '| topic | messages |', '|---|---:|',
        *(f'| {t} | {n} |' for t, n in sorted(digest.counts.items())), '']
    return '\n'.join(lines)
