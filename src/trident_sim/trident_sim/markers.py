"""Simulated Vicon head markers (pure core): layout, noise, latency, drops and occlusion.

Layout (docs/contract.md#markers, ``markers`` in the robot file): four markers rigid on link 1
around the head point P1, at +-0.02 m along link 1 (head1, head2) and +-0.02 m across it (head3,
head4), all 0.015 m out of the wall, so their centroid is P1 + 0.015 m wall-z. Positions are
published in the world frame.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

import numpy as np

from trident_common.frames import WALL_ORIGIN, WALL_TILT, WALL_YAW, wall_rotation
from trident_common.robot import default_robot

_LAYOUT = default_robot().markers
ALONG = _LAYOUT.along  # [m] marker offset along link 1 (robot file markers.along)
ACROSS = _LAYOUT.across  # [m] marker offset across link 1 in the wall plane (markers.across)
HEIGHT = _LAYOUT.height  # [m] marker height out of the wall (markers.height)
MARKER_RATE = 100.0  # [Hz] Vicon frame rate (docs/contract.md#markers)


def marker_positions_wall(head: np.ndarray, theta1: float) -> np.ndarray:
    """Return head1..head4 (4, 3) [m] in the wall frame for head P1 (2,) and link-1 angle."""
    e1 = np.array([math.cos(theta1), math.sin(theta1)])
    n1 = np.array([-e1[1], e1[0]])
    xy = np.asarray(head, dtype=float) + np.array([ALONG * e1, -ALONG * e1, ACROSS * n1,
                                                   -ACROSS * n1])
    return np.column_stack([xy, np.full(4, HEIGHT)])


@dataclass(frozen=True)
class MarkerConfig:
    """Measurement model of the mocap system."""

    noise: float = 0.0  # [m] standard deviation per coordinate
    latency: float = 0.0  # [s] from capture to publication
    drop_rate: float = 0.0  # [-] probability that a whole frame is lost
    occlusion_rate: float = 0.0  # [-] probability, per marker and frame, of being unseen
    alpha: float = WALL_TILT  # [rad] wall tilt from vertical
    origin: tuple[float, float, float] = WALL_ORIGIN  # [m] wall origin in world
    seed: int = 0
    # Vicon loses the whole head cluster for dropout_duration [s] every dropout_period [s]
    # (0 = never), as it does for a few hundred ms during a jump in the lab.
    dropout_period: float = 0.0
    dropout_duration: float = 0.0
    yaw: float = WALL_YAW  # [rad] wall +x from world +x about world z

    def __post_init__(self) -> None:
        for name in ('noise', 'latency', 'dropout_period', 'dropout_duration'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'marker {name} = {value!r}: must be finite and >= 0')
        for name in ('drop_rate', 'occlusion_rate'):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f'marker {name} = {value!r}: must be in [0, 1]')


@dataclass(frozen=True)
class MarkerFrame:
    """One captured frame: world positions (4 x [x, y, z]) [m], occlusion flags (4,)."""

    frame_number: int
    t: float  # [s] capture time
    positions: list[list[float]]
    occluded: tuple[bool, ...]


class MarkerSource:
    """Capture frames from the simulated head; release them after the latency."""

    def __init__(self, config: MarkerConfig) -> None:
        self.config = config
        self.rng = np.random.default_rng(config.seed)
        self.frame_number = 0
        self.pending: deque[MarkerFrame] = deque()
        self.dropped = 0
        # The shared wall->world transform, unpacked once: capture runs at 100 Hz in the node.
        self._rot = wall_rotation(config.alpha, config.yaw).tolist()
        self._origin = [float(v) for v in config.origin]

    def capture(self, t: float, head: tuple[float, float], theta1: float) -> None:
        """Capture one Vicon frame at time ``t`` [s] of head P1 [m] (it may be dropped)."""
        cfg = self.config
        number = self.frame_number
        self.frame_number += 1
        if cfg.drop_rate and self.rng.random() < cfg.drop_rate:
            self.dropped += 1
            return
        if cfg.dropout_period and (t % cfg.dropout_period) < cfg.dropout_duration:
            self.dropped += 1
            return
        c, s = math.cos(theta1), math.sin(theta1)
        hx, hy = head
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self._rot
        ox, oy, oz = self._origin
        world = []
        for dx, dy in ((ALONG * c, ALONG * s), (-ALONG * c, -ALONG * s), (-ACROSS * s, ACROSS * c),
                       (ACROSS * s, -ACROSS * c)):
            x, y, z = hx + dx, hy + dy, HEIGHT
            world.append([r00 * x + r01 * y + r02 * z + ox, r10 * x + r11 * y + r12 * z + oy,
                          r20 * x + r21 * y + r22 * z + oz])
        if cfg.noise:
            noise = self.rng.normal(scale=cfg.noise, size=(4, 3)).tolist()
            world = [[a + b for a, b in zip(p, n, strict=True)]
                     for p, n in zip(world, noise, strict=True)]
        occluded = (False,) * 4
        if cfg.occlusion_rate:
            occluded = tuple(bool(v) for v in self.rng.random(4) < cfg.occlusion_rate)
            world = [[0.0, 0.0, 0.0] if o else p for p, o in zip(world, occluded, strict=True)]
        self.pending.append(MarkerFrame(number, t, world, occluded))

    def due(self, t: float) -> list[MarkerFrame]:
        """Return the frames whose latency has elapsed at time ``t`` [s]."""
        out = []
        while self.pending and self.pending[0].t + self.config.latency <= t + 1e-9:
            out.append(self.pending.popleft())
        return out
