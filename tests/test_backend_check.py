"""A second backend in a namespace is refused, and the first robot keeps its motors as they were.

docs/contract.md#one-backend-per-namespace: a second bringup on the same host is refused at once
by the host lock; a backend started without bringup is found over DDS during start-up, and the
refused bringup stops its own nodes without a disable that would reach the first robot.
"""
from __future__ import annotations

import pytest

from trident_bringup.motors import set_motors
from trident_common import names
from trident_common_ros import qos
from trident_msgs.msg import MotorState

pytestmark = pytest.mark.slow


def _bringup(processes, ns: str):
    return processes.start('trident_bringup', 'bringup', '--backend', 'sim', '--namespace', ns)


def _still_enabled(node, executor, spin, ns: str) -> list[MotorState]:
    """Return MotorState of ``ns`` received once the robot is its topic's only publisher."""
    topic = names.absolute(names.MOTOR_STATE, ns)
    assert spin(executor, lambda: node.count_publishers(topic) == 1, 30.0)
    states: list[MotorState] = []
    sub = node.create_subscription(MotorState, topic, states.append, qos.TELEMETRY)
    assert spin(executor, lambda: len(states) >= 20, 30.0)
    node.destroy_subscription(sub)
    return states


def test_second_bringup_in_a_namespace_is_refused_at_once_another_namespace_starts(
        processes, ros_domain, make_node, executor, spin):
    node = make_node('backend_check_probe')
    executor.add_node(node)
    first = _bringup(processes, 'r1')
    assert spin(executor, lambda: 'bringup: running' in processes.output(first), 90.0), \
        processes.output(first)
    print(set_motors(True, timeout=30.0, namespace='/r1'))
    second = _bringup(processes, 'r1')
    assert second.wait(60) == 1
    out = processes.output(second)
    assert (f'bringup: a Trident bringup (pid {first.pid}) on this host already runs the '
            f'backend of /r1/trident/enable on ROS_DOMAIN_ID={ros_domain}') in out, out
    assert 'started' not in out and 'motors:' not in out  # refused before starting anything
    other = _bringup(processes, 'r2')  # another robot on the same domain is welcome
    assert spin(executor, lambda: 'bringup: running' in processes.output(other), 90.0), \
        processes.output(other)
    assert all(s.enabled for s in _still_enabled(node, executor, spin, '/r1'))
    for proc in (other, first):
        assert processes.stop(proc, 60.0) == 0, processes.output(proc)


# timing: the DDS check listens 4 s (one Fast DDS announcement period + 1 s) for a backend
# already running; a probe starved beyond that would miss it
# (docs/contract.md#one-backend-per-namespace)
@pytest.mark.timing
def test_backend_started_without_bringup_is_found_over_dds_and_left_enabled(
        processes, ros_domain, make_node, executor, spin):
    node = make_node('backend_check_probe')
    executor.add_node(node)
    sim = processes.start('trident_sim', 'sim_node', '--ros-args', '-r', '__ns:=/r1')
    print(set_motors(True, timeout=60.0, namespace='/r1'))
    dup = _bringup(processes, 'r1')
    assert dup.wait(90) == 1
    out = processes.output(dup)
    assert ('bringup: another Trident backend already serves /r1/trident/enable on '
            f'ROS_DOMAIN_ID={ros_domain}') in out, out
    assert 'started trident_description/visualizer' in out  # found as the passive nodes start,
    assert 'started trident_sim/sim_node' not in out  # before our backend,
    assert 'motors:' not in out and 'running' not in out  # and stopped without a disable
    assert sim.poll() is None
    assert all(s.enabled for s in _still_enabled(node, executor, spin, '/r1'))
