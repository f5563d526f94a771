"""mocap_node over DDS: each input type, occlusions, dropped frames, bad input, telemetry."""
from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point, PoseStamped, Quaternion, TransformStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.time import Time

from trident_common import names
from trident_common.frames import wall_rotation, wall_to_world
from trident_common_ros import qos
from trident_mocap.markers import contract_markers
from trident_mocap.mocap_node import MocapNode
from trident_mocap.synthetic import staircase
from trident_msgs.msg import JumpMetrics, MarkerSet, TelemetryBatch

N_JUMPS = 4


def _stamp(t: float):
    return Time(nanoseconds=int(round(t * 1e9))).to_msg()


class Rig:
    """A MocapNode and a test node on one executor, with everything the node publishes."""

    def __init__(self, make_node, executor, spin, context, **params) -> None:
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        self.node = MocapNode(context=context, parameter_overrides=overrides)
        self.peer = make_node('mocap_test_peer')
        executor.add_node(self.node)
        executor.add_node(self.peer)
        self.executor, self.spin = executor, spin
        self.poses, self.jumps, self.diags = [], [], []
        self.peer.create_subscription(PoseStamped, names.HEAD_POSE, self.poses.append,
                                      qos.TELEMETRY)
        self.peer.create_subscription(JumpMetrics, names.JUMP_METRICS, self.jumps.append,
                                      qos.EVENTS)
        self.peer.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self.diags.append,
                                      qos.DIAGNOSTICS)

    def publisher(self, msg_type, topic):
        pub = self.peer.create_publisher(msg_type, topic, qos.TELEMETRY)
        assert self.spin(self.executor, lambda: pub.get_subscription_count() > 0, 5.0)
        return pub

    def received(self) -> int:
        return self.node.monitor.total['frames'] + self.node.monitor.total['errors']

    def pump(self, pub, msgs, batch: int = 25) -> None:
        """Publish in batches, each taken in by the node before the next (nothing lost)."""
        for i in range(0, len(msgs), batch):
            goal = self.received() + len(msgs[i:i + batch])
            for msg in msgs[i:i + batch]:
                pub.publish(msg)
            assert self.spin(self.executor, lambda g=goal: self.received() >= g, 5.0,
                             step=0.001)

    def diag_value(self, key: str) -> str:
        return {kv.key: kv.value for kv in self.diags[-1].status[0].values}[key]

    def destroy(self) -> None:
        self.executor.remove_node(self.node)
        self.node.destroy_node()


@pytest.fixture
def rig(make_node, executor, spin, rclpy_context):
    rigs = []

    def factory(**params):
        r = Rig(make_node, executor, spin, rclpy_context, **params)
        rigs.append(r)
        return r

    yield factory
    for r in rigs:
        r.destroy()


def _capture(seed: int = 1):
    t, head, truth = staircase(N_JUMPS, seed=seed, noise=0.0)
    head = head + [0.3, 0.5]  # away from the world origin, which means "occluded"
    theta = -math.pi / 2 + 0.1 * np.sin(t)
    return t + 100.0, head, theta, truth


def _marker_msgs(t, head, theta, *, drop=(), occlude=(), partial=(), scale=1.0):
    world = contract_markers(head, theta) * scale
    msgs = []
    for i in range(len(t)):
        if i in drop:
            continue
        msg = MarkerSet()
        msg.header.stamp = _stamp(t[i])
        msg.header.frame_id = names.FRAME_WORLD
        msg.frame_number = 1000 + i
        msg.names = list(names.HEAD_MARKERS)
        # occlude: two markers hidden (below min_markers); partial: one hidden (fitted)
        hidden = [(i in occlude and k in (1, 2)) or (i in partial and k == 1) for k in range(4)]
        pts = []
        for k in range(4):
            x, y, z = (0.0, 0.0, 0.0) if hidden[k] else world[i, k]
            pts.append(Point(x=float(x), y=float(y), z=float(z)))
        msg.positions = pts
        msg.occluded = hidden
        msgs.append(msg)
    return msgs


def _check_jumps(rig, truth, tol=1e-3):
    assert rig.spin(rig.executor, lambda: len(rig.jumps) >= N_JUMPS - 1, 5.0)
    for msg, (rise, lateral, net) in zip(rig.jumps, truth, strict=False):
        assert msg.apex_rise == pytest.approx(rise, abs=tol)
        assert msg.net_rise == pytest.approx(net, abs=tol)
        assert msg.lateral_displacement == pytest.approx(lateral, abs=tol)
        assert msg.header.frame_id == names.FRAME_WALL
    assert [m.jump_index for m in rig.jumps] == list(range(len(rig.jumps)))
    assert [m.direction for m in rig.jumps[:2]] == [JumpMetrics.DIRECTION_LEFT,
                                                     JumpMetrics.DIRECTION_RIGHT]


def test_markers_give_wall_head_pose_jumps_and_diagnostics(rig) -> None:
    t, head, theta, truth = _capture()
    r = rig(use_telemetry=False)
    pub = r.publisher(MarkerSet, names.MOCAP_MARKERS)
    drop = {30, 31, 32, 100}
    occlude = set(range(50, 55))
    partial = {120, 121}
    r.pump(pub, _marker_msgs(t, head, theta, drop=drop, occlude=occlude, partial=partial))
    _check_jumps(r, truth)
    expected = len(t) - len(drop) - len(occlude)
    assert r.spin(r.executor, lambda: len(r.poses) >= expected, 3.0)
    # Nothing more may arrive: poses come in frame order, so once a sentinel frame's pose is
    # here, no pose of an earlier frame is still on its way.
    sentinel = _marker_msgs(t[-1:] + 0.01, head[-1:], theta[-1:])[0]
    sentinel.frame_number = 1000 + len(t)
    r.pump(pub, [sentinel], batch=1)
    assert r.spin(r.executor, lambda: len(r.poses) > expected, 3.0)
    assert r.poses[-1].header.stamp == sentinel.header.stamp
    r.poses.pop()
    # Dropped frames and frames with too few markers give no pose; a frame with one marker
    # hidden is fitted from the learned layout; all are the head point in 'wall'.
    assert len(r.poses) == expected
    by_time = {round(p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 - 100.0, 4): p
               for p in r.poses}
    assert not {round(t[i] - 100.0, 4) for i in drop | occlude} & set(by_time)
    for i in partial:
        fitted = by_time[round(t[i] - 100.0, 4)]
        assert fitted.pose.position.x == pytest.approx(head[i, 0], abs=1e-6)
        assert fitted.pose.position.y == pytest.approx(head[i, 1], abs=1e-6)
    p = by_time[round(t[10] - 100.0, 4)]
    assert p.header.frame_id == names.FRAME_WALL
    assert p.pose.position.x == pytest.approx(head[10, 0], abs=1e-9)
    assert p.pose.position.y == pytest.approx(head[10, 1], abs=1e-9)
    assert p.pose.position.z == 0.0
    assert 2 * math.atan2(p.pose.orientation.z, p.pose.orientation.w) == pytest.approx(
        theta[10], abs=1e-9)
    assert r.spin(r.executor, lambda: len(r.diags) >= 1, 3.0)
    assert r.spin(r.executor, lambda: r.diag_value('dropped frames (total)') == '4', 3.0)
    assert float(r.diag_value('latency max [s]')) > 0.0
    # Diagnostics are periodic: wait for one that counts every frame (+ the sentinel).
    total = str(len(t) - len(drop) + 1)
    assert r.spin(r.executor, lambda: r.diag_value('frames (total)') == total, 5.0), (
        r.diag_value('frames (total)'))


def test_pose_input_in_millimetres(rig) -> None:
    t, head, theta, truth = _capture(2)
    r = rig(input_type='pose', units='mm', use_telemetry=False)
    pub = r.publisher(PoseStamped, names.MOCAP_POSE)
    msgs = []
    for i in range(len(t)):
        msg = PoseStamped()
        msg.header.stamp = _stamp(t[i])
        msg.header.frame_id = names.FRAME_WORLD
        p = wall_to_world(np.array([head[i, 0], head[i, 1], 0.015])) * 1000.0
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, p)
        msg.pose.orientation = _body_quat(theta[i])
        msgs.append(msg)
    r.pump(pub, msgs)
    _check_jumps(r, truth)
    assert r.spin(r.executor, lambda: len(r.poses) == len(t), 3.0)
    assert r.poses[7].pose.position.y == pytest.approx(head[7, 1], abs=1e-9)


def _body_quat(theta: float):
    """Quaternion (world) of a body whose x axis is at ``theta`` in the wall plane."""
    c, s = math.cos(theta), math.sin(theta)
    r = wall_rotation() @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    w = math.sqrt(1.0 + np.trace(r)) / 2.0
    return Quaternion(x=(r[2, 1] - r[1, 2]) / (4 * w), y=(r[0, 2] - r[2, 0]) / (4 * w),
                      z=(r[1, 0] - r[0, 1]) / (4 * w), w=w)


def test_transform_input_like_vicon_bridge(rig) -> None:
    t, head, theta, truth = _capture(3)
    r = rig(input_type='transform', use_telemetry=False)
    pub = r.publisher(TransformStamped, names.MOCAP_TRANSFORM)
    msgs = []
    for i in range(len(t)):
        msg = TransformStamped()
        msg.header.stamp = _stamp(t[i])
        msg.header.frame_id = names.FRAME_WORLD
        msg.child_frame_id = 'trident'
        p = wall_to_world(np.array([head[i, 0], head[i, 1], 0.0]))
        if i == 40:
            p = np.zeros(3)  # an occluded body reported as the origin
        tr = msg.transform.translation
        tr.x, tr.y, tr.z = map(float, p)
        msg.transform.rotation = _body_quat(theta[i])
        msgs.append(msg)
    r.pump(pub, msgs)
    _check_jumps(r, truth)
    assert r.spin(r.executor, lambda: len(r.poses) == len(t) - 1, 3.0)
    assert r.poses[3].pose.position.x == pytest.approx(head[3, 0], abs=1e-9)


def test_bad_input_is_reported_and_the_node_keeps_running(rig) -> None:
    t, head, theta, truth = _capture(4)
    r = rig(use_telemetry=False)
    pub = r.publisher(MarkerSet, names.MOCAP_MARKERS)
    bad = _marker_msgs(t[:5], head[:5], theta[:5])[0]
    bad.occluded = [False]  # 4 names, 4 positions, 1 flag
    r.pump(pub, [bad])
    assert r.spin(r.executor, lambda: any(
        d.status[0].level == b'\x02' and '4 positions and 1 occluded flags' in d.status[0].message
        for d in r.diags), 4.0)
    r.pump(pub, _marker_msgs(t[:20], head[:20], theta[:20], scale=1000.0))  # mm with units=m
    assert r.spin(r.executor, lambda: any(
        d.status[0].level == b'\x02' and 'is the input in mm' in d.status[0].message
        for d in r.diags), 4.0)
    assert not r.poses
    r.pump(pub, _marker_msgs(t, head, theta))  # still working afterwards
    _check_jumps(r, truth)


def test_parameters_are_validated(rig) -> None:
    r = rig()
    result = r.node.set_parameters([Parameter('units', value='inch')])[0]
    assert not result.successful and "units 'inch'" in result.reason
    result = r.node.set_parameters([Parameter('wall_origin', value=[0.0, math.nan, 0.0])])[0]
    assert not result.successful and 'wall_origin' in result.reason
    assert r.node.set_parameters([Parameter('min_jump', value=0.004)])[0].successful
    assert r.node.analyzer.params.min_jump == 0.004


def test_motor_work_from_telemetry_batches(rig) -> None:
    t, head, theta, truth = _capture(5)
    r = rig(k_t=0.1)
    markers = r.publisher(MarkerSet, names.MOCAP_MARKERS)
    batches = r.peer.create_publisher(TelemetryBatch, names.TELEMETRY_BATCH, qos.BATCH)
    assert r.spin(r.executor, lambda: batches.get_subscription_count() > 0, 5.0)
    stamps = np.arange(t[0], t[-1], 0.005)
    sent = 0
    for i in range(0, len(stamps), 10):  # 10 samples a batch, as sim_node at real time
        chunk = stamps[i:i + 10]
        n = len(chunk)
        batches.publish(TelemetryBatch(stamps=[_stamp(tk) for tk in chunk],
                                       position=[0.0] * 2 * n, velocity=[2.0, -2.0] * n,
                                       effort=[0.0] * 2 * n, current=[0.5, -0.5] * n,
                                       duty=[0.0] * 2 * n, bus_voltage=[11.0] * n))
        sent += n
        assert r.spin(r.executor, lambda g=sent: len(r.node._telemetry) * 10 + sum(
            len(c[0]) for c in r.node.analyzer.joints.chunks) >= g, 5.0, step=0.001)
    r.pump(markers, _marker_msgs(t, head, theta))
    _check_jumps(r, truth)
    for msg in r.jumps:
        assert msg.motor_work == pytest.approx(2 * 0.1 * 0.5 * 2.0 * msg.duration, rel=1e-6)
        assert msg.efficiency == pytest.approx(0.162 * 9.81 * msg.apex_rise / msg.motor_work)


WALL_FILE = """wall:
  tilt: {value: 0.30194196, unit: rad, source: 'calibrate_wall test'}
  yaw: {value: -0.0733038, unit: rad, source: 'calibrate_wall test'}
  origin: {value: [0.512, 1.734, 0.061], unit: m, source: 'calibrate_wall test'}
"""


def test_a_calibrated_wall_file_maps_the_markers_and_sets_the_static_tf(rig, tmp_path) -> None:
    from tf2_msgs.msg import TFMessage

    path = tmp_path / 'lab_wall.yaml'
    path.write_text(WALL_FILE)
    tilt, yaw, origin = 0.30194196, -0.0733038, (0.512, 1.734, 0.061)
    t, head, theta, truth = _capture(4)
    r = rig(use_telemetry=False, wall_file=str(path))
    assert (r.node.marker_config.alpha, r.node.marker_config.yaw,
            r.node.marker_config.origin) == (tilt, yaw, origin)
    static = []
    r.peer.create_subscription(TFMessage, names.TF_STATIC, static.append, qos.TF_STATIC)
    assert r.spin(r.executor, lambda: static, 5.0)
    q = static[0].transforms[0].transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(rot, wall_rotation(tilt, yaw), atol=1e-12)
    tr = static[0].transforms[0].transform.translation
    assert (tr.x, tr.y, tr.z) == origin
    pub = r.publisher(MarkerSet, names.MOCAP_MARKERS)
    msgs = _marker_msgs(t, head, theta)
    world = contract_markers(head, theta, alpha=tilt, yaw=yaw, origin=origin)
    for i, msg in enumerate(msgs):  # the same robot on the calibrated wall
        msg.positions = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in world[i]]
    r.pump(pub, msgs)
    _check_jumps(r, truth)
    assert r.spin(r.executor, lambda: len(r.poses) == len(t), 3.0)
    assert r.poses[7].pose.position.x == pytest.approx(head[7, 0], abs=1e-9)
    assert r.poses[7].pose.position.y == pytest.approx(head[7, 1], abs=1e-9)


def test_an_unusable_wall_file_stops_the_node_at_start_naming_it(rclpy_context, tmp_path):
    from trident_common_ros.parameters import ParameterError

    path = tmp_path / 'lab_wall.yaml'
    path.write_text(WALL_FILE.replace('unit: rad, source', 'unit: deg, source', 1))
    with pytest.raises(ParameterError, match=r"wall_file: wall\.tilt: unit 'deg', expected "
                       r"'rad' \(.*lab_wall\.yaml\)"):
        MocapNode(context=rclpy_context, parameter_overrides=[
            Parameter('wall_file', value=str(path))])
    with pytest.raises(ParameterError, match=r'wall_file: cannot read robot file .*absent'):
        MocapNode(context=rclpy_context, parameter_overrides=[
            Parameter('wall_file', value=str(tmp_path / 'absent.yaml'))])
