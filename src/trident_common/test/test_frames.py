import math

import numpy as np

from trident_common.frames import wall_rotation, wall_to_world, world_to_wall


def test_wall_rotation_is_proper_orthonormal():
    r = wall_rotation(math.radians(20))
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == np.float64(1.0) or abs(np.linalg.det(r) - 1) < 1e-12


def test_up_the_wall_rises_by_cos_alpha():
    p = wall_to_world(np.array([0.0, 1.0, 0.0]), math.radians(20))
    assert p[2] == np.float64(math.cos(math.radians(20)))
    assert p[1] > 0  # leans away from the viewer behind the robot


def test_round_trip_with_origin():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(50, 3))
    origin = np.array([0.3, -1.0, 0.5])
    back = world_to_wall(wall_to_world(pts, 0.3, origin), 0.3, origin)
    np.testing.assert_allclose(back, pts, atol=1e-12)


def test_vertical_wall_maps_wall_y_to_world_z():
    np.testing.assert_allclose(wall_to_world([0.0, 2.0, 0.0], 0.0), [0, 0, 2], atol=1e-15)


def test_yaw_turns_the_wall_about_world_z_and_keeps_x_level():
    yaw, alpha = math.radians(30), math.radians(20)
    r = wall_rotation(alpha, yaw)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(r[:, 0], [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-15)
    # up the wall still rises by cos(alpha), and yaw only turns the horizontal part
    np.testing.assert_allclose(r[:, 1], [-math.sin(yaw) * math.sin(alpha),
                                         math.cos(yaw) * math.sin(alpha), math.cos(alpha)],
                               atol=1e-15)
    pts = np.random.default_rng(2).normal(size=(20, 3))
    origin = np.array([0.3, -1.0, 0.5])
    back = world_to_wall(wall_to_world(pts, alpha, origin, yaw), alpha, origin, yaw)
    np.testing.assert_allclose(back, pts, atol=1e-12)
    np.testing.assert_array_equal(wall_rotation(alpha, 0.0), wall_rotation(alpha))
