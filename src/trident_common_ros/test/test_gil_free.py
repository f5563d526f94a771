"""GilFreePublisher: byte-identical delivery over DDS, and the GIL released while it writes."""
import statistics
import threading
import time

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray

from trident_common_ros import qos
from trident_common_ros.gil_free import GilFreePublisher, PublishError


def test_messages_and_cdr_arrive_as_rclpy_would_deliver_them(make_node, executor, spin):
    node = make_node('gil_free')
    executor.add_node(node)
    got = []
    node.create_subscription(JointState, 'joint_states', got.append, qos.TELEMETRY)
    pub = GilFreePublisher(node.create_publisher(JointState, 'joint_states', qos.TELEMETRY))
    assert spin(executor, lambda: pub.publisher.get_subscription_count() > 0, 10)
    first = JointState(name=['joint1', 'joint2'], position=[0.25, -1.5], velocity=[3.0, 0.0])
    first.header.stamp.sec, first.header.frame_id = 17, 'head'
    second = JointState(name=['joint1'], effort=[0.125])
    pub.publish(first)
    pub.publish_cdr(serialize_message(second))
    assert spin(executor, lambda: len(got) == 2, 10), got
    assert got == [first, second]


# Timing-bound on purpose: what is measured is whether another thread runs *during* the call.
# Both publishers are measured in turn under the same load, and only their ratio is asserted.
@pytest.mark.timing
def test_another_thread_runs_while_a_publish_is_inside_dds(make_node):
    """A 50 MB message takes DDS tens of ms to copy; rclpy's own publish holds the GIL for it."""
    node = make_node('gil_free_big')
    rclpy_pub = node.create_publisher(UInt8MultiArray, 'big', qos.COMMAND)
    gil_free = GilFreePublisher(rclpy_pub)
    data = serialize_message(UInt8MultiArray(data=bytes(50_000_000)))
    count, stop = [0], threading.Event()

    def watch():
        while not stop.is_set():
            count[0] += 1

    def progress(publish) -> float:
        """The watcher's iterations per ms of ``publish(data)``."""
        c0, t0 = count[0], time.perf_counter()
        publish(data)
        return (count[0] - c0) / ((time.perf_counter() - t0) * 1e3)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        rates = [(progress(rclpy_pub.publish), progress(gil_free.publish_cdr))
                 for _ in range(3)]
    finally:
        stop.set()
        watcher.join()
    held = statistics.median(r for r, _ in rates)
    released = statistics.median(r for _, r in rates)
    assert released > 3.0 * held, rates


def test_a_publish_after_shutdown_names_the_topic(make_node, rclpy_context):
    node = make_node('gil_free_late')
    pub = GilFreePublisher(node.create_publisher(JointState, 'late', qos.TELEMETRY))
    rclpy_context.try_shutdown()
    try:
        pub.publish(JointState())
    except PublishError as err:
        assert '/late' in str(err) and 'context is invalid' in str(err)
    else:
        raise AssertionError('a publish on a shut-down context succeeded')
