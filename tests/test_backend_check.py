"""A second backend in a namespace is refused, and the first robot keeps its motors as they were.

docs/contract.md#one-backend-per-namespace: a second bringup on the same host is refused at once
by the host lock; a backend started without bringup is found over DDS during start-up (its
claim), and the refused bringup stops its own nodes without a disable that would reach the first
robot. After the check, an older claim makes a bringup yield, a newer one is reported.
"""
from __future__ import annotations

import re

import pytest
from std_msgs.msg import String

from trident_bringup.motors import set_motors
from trident_common import names
from trident_common.claim import BackendClaim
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


def _child_pid(output: str, label: str) -> int:
    return int(re.search(rf'started {label} \(pid (\d+)\)', output).group(1))


def test_second_bringup_in_a_namespace_is_refused_at_once_another_namespace_starts(
        processes, ros_domain, make_node, executor, spin):
    node = make_node('backend_check_probe')
    executor.add_node(node)
    claims: list[BackendClaim] = []
    node.create_subscription(String, names.absolute(names.BACKEND_CLAIM, '/r1'),
                             lambda m: claims.append(BackendClaim.from_json(m.data)),
                             qos.CLAIM_LISTENER)
    first = _bringup(processes, 'r1')
    assert spin(executor, lambda: 'bringup: running' in processes.output(first), 90.0), \
        processes.output(first)
    # our own backend's claim was not taken for another's
    assert spin(executor, lambda: claims, 10.0)
    out = processes.output(first)
    assert [c.pid for c in claims] == [_child_pid(out, 'trident_sim/sim_node')], claims
    assert 'bringup: warning' not in out and 'another Trident backend' not in out, out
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

    # after the check: an older claim appears in r2 (a backend whose announcement came late),
    # so the r2 bringup, the newer, yields without a disable call
    older = BackendClaim('older-backend', '/r2/sim_node', 'lab9', 4242, 1.0e9)
    latched = node.create_publisher(String, names.absolute(names.BACKEND_CLAIM, '/r2'),
                                    qos.LATCHED)
    latched.publish(String(data=older.to_json()))
    assert spin(executor, lambda: other.poll() is not None, 60.0), processes.output(other)
    out = processes.output(other)
    assert other.returncode == 1, out
    assert ('another Trident backend (/r2/sim_node on host lab9, pid 4242, started 2001-09-09 '
            '01:46:40 UTC) claims /r2/trident/enable on ROS_DOMAIN_ID=') in out, out
    assert 'ours is the newer and yields; stopped without disabling' in out, out
    assert 'bringup: motors:' not in out

    # a newer backend in r1, started by hand: the r1 bringup names it and keeps running
    late = processes.start('trident_sim', 'sim_node', '--ros-args', '-r', '__ns:=/r1')
    warning = (f'bringup: warning: another Trident backend (/r1/sim_node on host '
               f'{claims[0].host}, pid {late.pid}')
    assert spin(executor, lambda: warning in processes.output(first), 60.0), \
        processes.output(first)
    assert 'after ours: the newer one yields' in processes.output(first)
    assert first.poll() is None
    assert processes.stop(late, 30.0) == 0
    assert processes.stop(first, 60.0) == 0, processes.output(first)


# timing: the DDS check listens 4 s (one Fast DDS announcement period + 1 s) for a backend
# already running; a probe starved beyond that would see its claim only after settling (and
# yield then, after "running") (docs/contract.md#one-backend-per-namespace)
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
    assert ('bringup: another Trident backend (/r1/sim_node on host ') in out, out
    assert (f', pid {sim.pid}, started ') in out, out  # the hand-started one, named
    assert ('already serves /r1/trident/enable on '
            f'ROS_DOMAIN_ID={ros_domain}') in out, out
    assert 'started trident_sim/sim_node' in out  # everything started at once but
    assert 'trident_gait/gait_node' not in out  # gait_node, which waits for the check,
    assert 'bringup: motors:' not in out and 'running' not in out  # stopped without a disable
    assert sim.poll() is None
    assert all(s.enabled for s in _still_enabled(node, executor, spin, '/r1'))
