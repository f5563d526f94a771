"""The wall and mocap-world frames (pure numpy).

``wall``: x lateral (right positive, seen from behind the robot), y up the wall, z out of the wall.
``world`` (Vicon): z vertically up. The wall is tilted ``alpha`` from vertical and turned ``yaw``
about world z: with yaw = 0, world x = wall x and world y points horizontally into the wall, so
wall +y = (0, sin a, cos a) and wall +z = (0, -cos a, sin a) in world
(docs/frames.md#wall-in-world).
"""
from __future__ import annotations

import math

import numpy as np

from trident_common.robot import default_robot

WALL_TILT = default_robot().wall.tilt  # [rad], alpha (wall.yaml)
WALL_ORIGIN = default_robot().wall.origin  # [m], wall-frame origin in the mocap world (wall.yaml)
WALL_YAW = default_robot().wall.yaw  # [rad], wall x from world x about world z (wall.yaml)


def wall_rotation(alpha: float = WALL_TILT, yaw: float = WALL_YAW) -> np.ndarray:
    """Return R whose columns are the wall axes in world coordinates (p_world = R p_wall + o).

    R = Rz(yaw) Rx(pi/2 - alpha): tilt about world x, then yaw about world z.
    """
    s, c = math.sin(alpha), math.cos(alpha)
    tilt = np.array([[1.0, 0.0, 0.0],
                     [0.0, s, -c],
                     [0.0, c, s]])
    if yaw == 0.0:
        return tilt
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]) @ tilt


def wall_to_world(points: np.ndarray, alpha: float = WALL_TILT,
                  origin: np.ndarray | None = None, yaw: float = WALL_YAW) -> np.ndarray:
    """Map wall-frame points (..., 3) [m] to world; ``origin`` is the wall origin in world."""
    out = np.asarray(points, dtype=float) @ wall_rotation(alpha, yaw).T
    return out if origin is None else out + np.asarray(origin, dtype=float)


def world_to_wall(points: np.ndarray, alpha: float = WALL_TILT,
                  origin: np.ndarray | None = None, yaw: float = WALL_YAW) -> np.ndarray:
    """Map world-frame points (..., 3) [m] to the wall frame (inverse of :func:`wall_to_world`)."""
    p = np.asarray(points, dtype=float)
    if origin is not None:
        p = p - np.asarray(origin, dtype=float)
    return p @ wall_rotation(alpha, yaw)
