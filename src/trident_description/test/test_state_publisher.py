"""state_publisher over DDS: latched description, static and moving TF, refusals at start-up."""
from __future__ import annotations

import numpy as np
from pytransform3d.urdf import UrdfTransformManager
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
import yaml

from trident_common_ros import qos
from trident_msgs.msg import TelemetryBatch

JOINTS = [(0.4, -0.7), (-1.2, 0.3), (0.0, 1.5)]


def _collect(node, topic, msg_type, profile: QoSProfile) -> list:
    got: list = []
    node.create_subscription(msg_type, topic, got.append, profile)
    return got


def test_description_and_tf_agree_with_an_independent_parser(processes, make_node, executor,
                                                             spin):
    proc = processes.start('trident_description', 'state_publisher', '--ros-args', '-p',
                           'frame_prefix:=r1/')
    node = make_node('tf_probe')
    executor.add_node(node)
    descriptions = _collect(node, '/robot_description', String, qos.LATCHED)
    static = _collect(node, '/tf_static', TFMessage, qos.TF_STATIC)
    moving = _collect(node, '/tf', TFMessage, qos.TF)
    assert spin(executor, lambda: descriptions and static, 20.0), processes.output(proc)
    tm = UrdfTransformManager()
    tm.load_urdf(descriptions[0].data)
    fixed = {t.child_frame_id: t for t in static[0].transforms}
    assert {'r1/link1', 'r1/head1', 'r1/head4', 'r1/tail'} <= set(fixed)
    marker = fixed['r1/head3'].transform.translation
    np.testing.assert_allclose([marker.x, marker.y, marker.z],
                               tm.get_transform('head3', 'head')[:3, 3], atol=1e-12)
    pub = node.create_publisher(JointState, '/joint_states', qos.TELEMETRY)
    assert spin(executor, lambda: pub.get_subscription_count() > 0, 10.0)
    for i, (q1, q2) in enumerate(JOINTS):
        msg = JointState(name=['joint1', 'joint2'], position=[q1, q2])
        msg.header.stamp.sec = 100 + i
        pub.publish(msg)
    assert spin(executor, lambda: len(moving) >= len(JOINTS), 10.0), processes.output(proc)
    for i, (q1, q2) in enumerate(JOINTS):
        tf = {t.child_frame_id: t for t in moving[i].transforms}
        assert set(tf) == {'r1/link2', 'r1/link3'}
        assert all(t.header.stamp.sec == 100 + i for t in tf.values())
        assert tf['r1/link2'].header.frame_id == 'r1/link1'
        tm.set_joint('joint1', q1)
        tm.set_joint('joint2', q2)
        for child, parent in (('link2', 'link1'), ('link3', 'link2')):
            want = tm.get_transform(child, parent)
            t = tf[f'r1/{child}'].transform
            np.testing.assert_allclose([t.translation.x, t.translation.y, t.translation.z],
                                       want[:3, 3], atol=1e-12)
            angle = 2.0 * np.arctan2(t.rotation.z, t.rotation.w)
            np.testing.assert_allclose(np.arctan2(want[1, 0], want[0, 0]), angle, atol=1e-12)
    # at most publish_frequency (50 Hz) per second of stamps: 20 messages 5 ms apart -> 5
    before = len(moving)
    for k in range(21):
        msg = JointState(name=['joint1', 'joint2'], position=[0.0, 0.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = (200, 5_000_000 * k) if k < 20 \
            else (201, 0)
        pub.publish(msg)
    assert spin(executor, lambda: any(m.transforms[0].header.stamp.sec == 201
                                      for m in moving[before:]), 10.0)
    kept = [m.transforms[0].header.stamp.nanosec for m in moving[before:-1]]
    assert kept == [0, 20_000_000, 40_000_000, 60_000_000, 80_000_000]
    bad = JointState(name=['joint1', 'joint2'], position=[0.1])
    pub.publish(bad)
    assert spin(executor, lambda: 'message ignored' in processes.output(proc), 10.0)
    assert proc.poll() is None
    assert processes.stop(proc) == 0


def test_telemetry_batches_give_the_tf_of_their_samples_at_the_publish_frequency(
        processes, make_node, executor, spin):
    from builtin_interfaces.msg import Time

    proc = processes.start('trident_description', 'state_publisher', '--ros-args', '-p',
                           'joint_input:=telemetry_batch')
    node = make_node('tf_batch_probe')
    executor.add_node(node)
    moving: list = []
    tf_sub = node.create_subscription(TFMessage, '/tf', moving.append, qos.TF)
    pub = node.create_publisher(TelemetryBatch, '/trident/telemetry_batch', qos.BATCH)
    assert spin(executor, lambda: pub.get_subscription_count() > 0
                and tf_sub.get_publisher_count() > 0, 20.0), processes.output(proc)
    # Until one batch has come through both ways matched, a best-effort reader may drop it.
    def warm() -> bool:
        pub.publish(TelemetryBatch(stamps=[Time(sec=100)], position=[0.0, 0.0]))
        return spin(executor, lambda: moving, 0.2)
    assert spin(executor, warm, 20.0), processes.output(proc)
    moving.clear()
    # 20 samples 5 ms apart in two batches (as sim_node sends them), then one a second later
    stamps = [Time(sec=200, nanosec=5_000_000 * k) for k in range(20)] + [Time(sec=201)]
    for chunk in (stamps[:10], stamps[10:20], stamps[20:]):
        n = len(chunk)
        pub.publish(TelemetryBatch(stamps=chunk, position=[0.4, -0.7] * n))
    assert spin(executor, lambda: len(moving) >= 3, 10.0), processes.output(proc)
    kept = sorted({(t.header.stamp.sec, t.header.stamp.nanosec)
                   for m in moving for t in m.transforms})
    assert kept == [(200, 0), (200, 20_000_000), (200, 40_000_000), (200, 60_000_000),
                    (200, 80_000_000), (201, 0)]  # publish_frequency 50 Hz of stamps
    assert all(len(m.transforms) % 2 == 0 for m in moving)  # link2 and link3 each sample
    bad = TelemetryBatch(stamps=[Time(sec=202)], position=[0.1])
    pub.publish(bad)
    assert spin(executor, lambda: 'batch ignored' in processes.output(proc), 10.0)
    assert proc.poll() is None
    assert processes.stop(proc) == 0


def test_negative_mass_in_the_robot_file_is_refused_at_start_up(processes, tmp_path):
    overlay = tmp_path / 'heavy.yaml'
    overlay.write_text(yaml.safe_dump({'link': {'mass': -0.054}}))
    proc = processes.start('trident_description', 'state_publisher', '--ros-args', '-p',
                           f'robot_overlays:=[{overlay}]')
    assert proc.wait(20.0) == 2
    out = processes.output(proc)
    assert 'refusing to start' in out and 'link.mass' in out, out


def test_bad_frame_prefix_is_refused_naming_the_rule(processes):
    proc = processes.start('trident_description', 'state_publisher', '--ros-args', '-p',
                           'frame_prefix:=/r1/')
    assert proc.wait(20.0) == 2
    assert "no leading '/'" in processes.output(proc)
