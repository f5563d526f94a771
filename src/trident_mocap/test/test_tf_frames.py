"""TF of a live simulated robot: world->wall, wall->head (mocap), wall->head_truth, the chain.

sim_node, mocap_node and state_publisher as child processes over DDS, one jump. Checks that
mocap's TF carries the head pose's stamps and values, that the sim's ground truth sits where
mocap measures (no marker noise), and that truth + chain TF put P2..P4 where the sim does.
"""
from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped
import numpy as np
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from tf2_msgs.msg import TFMessage

from trident_common import names
from trident_common.robot import default_robot
from trident_common_ros import qos
from trident_common_ros.services import call_idempotent
from trident_msgs.msg import GaitPulse, PulseStatus
from trident_sim.dynamics import link_points

DEG = math.radians


def _key(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def test_tf_from_mocap_sim_truth_and_chain_agree(processes, make_node, executor, spin):
    sim = processes.start('trident_sim', 'sim_node', '--ros-args', '-p', 'publish_clock:=true',
                          '-p', 'real_time_factor:=0.5')
    processes.start('trident_mocap', 'mocap_node', '--ros-args', '-p', 'use_sim_time:=true')
    processes.start('trident_description', 'state_publisher', '--ros-args', '-p',
                    'publish_frequency:=1000.0')
    node = make_node('tf_frames_test')
    executor.add_node(node)
    poses: list[PoseStamped] = []
    tf: list[TFMessage] = []
    static: list[TFMessage] = []
    joints: list[JointState] = []
    status: list[PulseStatus] = []
    node.create_subscription(PoseStamped, names.HEAD_POSE, poses.append, qos.TELEMETRY)
    # deeper than qos.TF: this test keeps every transform, while the executor may lag
    node.create_subscription(TFMessage, names.TF, tf.append, qos.TELEMETRY)
    node.create_subscription(TFMessage, names.TF_STATIC, static.append, qos.TF_STATIC_LISTENER)
    node.create_subscription(JointState, names.JOINT_STATES, joints.append, qos.TELEMETRY)
    node.create_subscription(PulseStatus, names.PULSE_STATUS, status.append, qos.COMMAND)
    pub = node.create_publisher(GaitPulse, names.GAIT_PULSE, qos.COMMAND)
    enable = node.create_client(SetBool, names.ENABLE)
    assert enable.wait_for_service(timeout_sec=20.0), processes.output(sim)
    assert spin(executor, lambda: len(poses) > 10 and pub.get_subscription_count() > 0
                and len(static) >= 2, 20.0), (len(poses), len(static), len(tf))
    reply = call_idempotent(enable, SetBool.Request(data=True),
                            lambda done, t: spin(executor, done, t), 10.0)
    assert reply is not None and reply.success
    pub.publish(GaitPulse(id=1, gamma_max=DEG(60), omega_c=DEG(1000), omega_e=DEG(900),
                          rest_time=0.1))
    assert spin(executor, lambda: any(s.state == PulseStatus.DONE for s in status), 20.0)
    spin(executor, lambda: False, 0.5)

    edges: dict[tuple[str, str], dict[int, object]] = {}
    for msg in [*tf, *static]:
        for t in msg.transforms:
            edges.setdefault((t.header.frame_id, t.child_frame_id), {})[_key(t.header.stamp)] = t
    wall = next(iter(edges[('world', 'wall')].values())).transform.rotation
    half = 0.5 * (0.5 * math.pi - default_robot().wall.tilt)
    assert (wall.x, wall.w) == (math.sin(half), math.cos(half))

    heads, truths = edges[('wall', 'head')], edges[('wall', 'head_truth')]
    last = max(heads)  # a pose may have arrived before the TF message sent after it
    for pose in poses:  # mocap's TF: the same stamps and values as its PoseStamped
        if _key(pose.header.stamp) > last:
            continue
        t = heads[_key(pose.header.stamp)].transform
        assert (t.translation.x, t.translation.y) == (pose.pose.position.x,
                                                      pose.pose.position.y)
        assert t.rotation.z == pose.pose.orientation.z
    common = sorted(set(heads) & set(truths))
    assert len(common) > 20  # the truth comes at 50 Hz
    for key in common:  # no marker noise: mocap measures the truth
        a, b = heads[key].transform, truths[key].transform
        assert math.hypot(a.translation.x - b.translation.x,
                          a.translation.y - b.translation.y) < 1e-6
        assert abs(_yaw(a.rotation) - _yaw(b.rotation)) < 1e-6

    links = edges[('link1', 'link2')], edges[('link2', 'link3')]
    L = default_robot().link.length
    moved = 0
    for key in sorted(set(truths) & set(links[0]) & set(links[1])):
        head = truths[key].transform
        pose = _planar(head)  # wall <- head (= link1: the fixed head_link1 is the identity)
        gammas = [_yaw(edge[key].transform.rotation) for edge in links]
        theta1 = _yaw(head.rotation)
        theta = np.array([theta1, theta1 + gammas[0], theta1 + sum(gammas)])
        want = link_points(L, theta, np.array([head.translation.x, head.translation.y]))
        for i, edge in enumerate(links):  # P2, P3: origins of link2, link3 through the TF chain
            pose = pose @ _planar(edge[key].transform)
            np.testing.assert_allclose(pose[:2, 2], want[i + 1], atol=1e-6)
        moved += abs(gammas[0]) > 0.1
    assert moved > 5  # the comparison covered the jump, not only the hanging robot


def _planar(transform) -> np.ndarray:
    """Return the 3x3 homogeneous matrix of a TF transform about z (the wall plane)."""
    yaw = _yaw(transform.rotation)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, transform.translation.x], [s, c, transform.translation.y],
                     [0.0, 0.0, 1.0]])
