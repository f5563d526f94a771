"""Replay over DDS: MCAP bags of this project and sqlite3 bags with standard types."""
from __future__ import annotations

import pytest
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from trident_bringup.bagtypes import make_typestore
from trident_bringup.bagwriter import BagWriter
from trident_bringup.playback import BagSource, Pacer, PlaybackError
from trident_common import names
from trident_common_ros import qos
from trident_msgs.msg import GaitPulse

T0 = 1_700_000_000_000_000_000  # [ns]
PERIOD = 20_000_000  # [ns], 50 Hz in the bag


def joint_state(i: int) -> JointState:
    msg = JointState()
    msg.header.stamp.sec = i
    msg.name = list(names.JOINT_NAMES)
    msg.position = [0.01 * i, -0.01 * i]
    return msg


def write_mcap_bag(path, n=40):
    with BagWriter(path, make_typestore()) as bag:
        js = bag.add_topic(names.JOINT_STATES, 'sensor_msgs/msg/JointState')
        gp = bag.add_topic(names.GAIT_PULSE, 'trident_msgs/msg/GaitPulse')
        for i in range(n):
            bag.write(js, T0 + i * PERIOD, serialize_message(joint_state(i)))
            if i % 10 == 0:
                bag.write(gp, T0 + i * PERIOD + 1, serialize_message(
                    GaitPulse(id=i, gamma_max=0.5, omega_c=5.0, omega_e=5.0)))


def write_sqlite_bag(path, n=40):
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=8, storage_plugin=StoragePlugin.SQLITE3) as bag:
        conn = bag.add_connection(names.JOINT_STATES, 'sensor_msgs/msg/JointState',
                                  typestore=store)
        for i in range(n):
            bag.write(conn, T0 + i * PERIOD, serialize_message(joint_state(i)))


class Inbox:
    """Received messages with their publish times [s] (the replayer's clock, not ours).

    The source timestamp is taken by the publisher when replay sends the message, so the span
    measures replay's pacing and not when this test's executor got round to the callback.
    """

    def __init__(self, node, msg_type, topic):
        self.items: list[tuple[float, object]] = []
        node.create_subscription(msg_type, topic, self.on_msg, qos.TELEMETRY)

    def on_msg(self, msg, info):
        self.items.append((info['source_timestamp'] * 1e-9, msg))


def test_pacer_scales_bag_time_by_rate():
    pacer = Pacer(bag_start=T0, wall_start=100.0, rate=2.0)
    assert pacer.wall_time(T0 + 1_000_000_000) == pytest.approx(100.5)
    assert pacer.bag_time(101.0) == T0 + 2_000_000_000
    with pytest.raises(PlaybackError, match='rate 0.0 must be > 0'):
        Pacer(T0, 0.0, 0.0)


def test_bag_source_names_a_missing_topic(tmp_path):
    write_mcap_bag(tmp_path / 'b')
    with pytest.raises(PlaybackError, match='has no topic /nope'):
        BagSource(tmp_path / 'b', ['/nope'])
    with pytest.raises(PlaybackError, match='cannot open bag'):
        BagSource(tmp_path / 'missing')


# Timing-bound on purpose: the pacing is what is tested. Publish stamps (see Inbox) keep the
# test's own scheduling out of it; replay schedules by absolute deadlines, so load delays a
# message, it does not stretch the span.
@pytest.mark.timing
@pytest.mark.parametrize('writer', [write_mcap_bag, write_sqlite_bag], ids=['mcap', 'sqlite3'])
def test_replay_republishes_every_message_with_scaled_timing(writer, make_node, executor, spin,
                                                             processes, tmp_path):
    writer(tmp_path / 'bag')
    node = make_node('listener')
    executor.add_node(node)
    inbox = Inbox(node, JointState, names.JOINT_STATES)
    proc = processes.start('trident_bringup', 'replay', str(tmp_path / 'bag'), '--rate', '2',
                           '--wait-for', names.JOINT_STATES)
    assert spin(executor, lambda: len(inbox.items) >= 40, 20.0), processes.output(proc)
    assert spin(executor, lambda: proc.poll() is not None, 10.0)
    assert proc.returncode == 0
    stamps = [m.header.stamp.sec for _, m in inbox.items]
    assert stamps == list(range(40))
    assert [list(m.position) for _, m in inbox.items][5] == [0.05, -0.05]
    span = inbox.items[-1][0] - inbox.items[0][0]
    assert span == pytest.approx(39 * 0.020 / 2, rel=0.25)  # 0.39 s at rate 2


def test_replay_filters_topics_loops_and_publishes_clock(make_node, executor, spin, processes,
                                                         tmp_path):
    write_mcap_bag(tmp_path / 'bag', n=20)
    node = make_node('listener')
    executor.add_node(node)
    inbox = Inbox(node, JointState, names.JOINT_STATES)
    pulses = Inbox(node, GaitPulse, names.GAIT_PULSE)
    clocks = Inbox(node, Clock, names.CLOCK)
    proc = processes.start('trident_bringup', 'replay', str(tmp_path / 'bag'), '--loop',
                           '--clock', '--topics', names.JOINT_STATES, '--wait-for',
                           names.JOINT_STATES)
    assert spin(executor, lambda: len(inbox.items) >= 45, 20.0), processes.output(proc)
    processes.stop(proc)
    stamps = [m.header.stamp.sec for _, m in inbox.items]
    assert stamps[:45] == (list(range(20)) * 3)[:45]
    assert pulses.items == []
    clock_ns = [c.clock.sec * 10**9 + c.clock.nanosec for _, c in clocks.items]
    assert len(clock_ns) > 20
    assert all(T0 <= t <= T0 + 19 * PERIOD for t in clock_ns)
