"""The URDF (read by an independent parser) puts links and markers where the simulator does."""
from __future__ import annotations

import math

import numpy as np
from pytransform3d.urdf import UrdfTransformManager

from trident_common.pulse import Pulse
from trident_common.robot import default_robot
from trident_description.urdf import robot_urdf
from trident_sim.dynamics import link_points
from trident_sim.markers import marker_positions_wall
from trident_sim.model import simulate_jump
from trident_sim.params import RobotParams

LATERAL = Pulse(math.radians(50), math.radians(2000), math.radians(900), 0.1)


def _head_in_wall(head: np.ndarray, theta1: float) -> np.ndarray:
    """wall <- head as a 4x4 matrix: the pose mocap_node and the sim's truth TF publish."""
    c, s = math.cos(theta1), math.sin(theta1)
    return np.array([[c, -s, 0.0, head[0]], [s, c, 0.0, head[1]], [0.0, 0.0, 1.0, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


def test_urdf_kinematics_match_sim_links_and_markers_along_a_jump():
    jump = simulate_jump(RobotParams(), LATERAL)
    tm = UrdfTransformManager()
    tm.load_urdf(robot_urdf(default_robot()))
    L = RobotParams().L
    samples = np.linspace(0, len(jump.t) - 1, 40).astype(int)
    assert np.ptp(jump.gamma[samples], axis=0).min() > 0.5  # the joints really move
    for k in samples:
        theta, head = jump.theta[k], jump.head[k]
        tm.set_joint('joint1', float(jump.gamma[k, 0]))
        tm.set_joint('joint2', float(jump.gamma[k, 1]))
        wall_head = _head_in_wall(head, float(theta[0]))
        sim_points = link_points(L, theta, head)  # P1..P4
        for frame, point in zip(('link1', 'link2', 'link3', 'tail'), sim_points, strict=True):
            urdf = (wall_head @ tm.get_transform(frame, 'head'))[:3, 3]
            np.testing.assert_allclose(urdf, [*point, 0.0], atol=1e-6)
        sim_markers = marker_positions_wall(head, float(theta[0]))
        for i, marker in enumerate(sim_markers):
            urdf = (wall_head @ tm.get_transform(f'head{i + 1}', 'head'))[:3, 3]
            np.testing.assert_allclose(urdf, marker, atol=1e-6)
