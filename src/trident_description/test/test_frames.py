"""The world -> wall transform on /tf_static is the wall file's rotation (tilt and yaw)."""
from __future__ import annotations

import math

import numpy as np

from trident_common.frames import wall_rotation
from trident_common.robot import Wall
from trident_description.frames import wall_in_world


def _matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_the_static_transform_rotates_as_the_wall_frame_with_tilt_and_yaw():
    for tilt, yaw in ((0.0, 0.0), (math.radians(20), 0.0), (math.radians(17.3),
                                                               math.radians(-4.2))):
        edge = wall_in_world(Wall(tilt, (0.5, 1.7, 0.06), yaw))
        assert (edge.parent, edge.child) == ('world', 'wall')
        assert edge.transform.translation == (0.5, 1.7, 0.06)
        q = edge.transform.rotation
        assert abs(math.fsum(v * v for v in q) - 1.0) < 1e-15
        np.testing.assert_allclose(_matrix(q), wall_rotation(tilt, yaw), atol=1e-15)
