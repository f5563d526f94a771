"""gait_node over DDS against the test-only fake backend (conftest.py): the failure paths.

The main behaviour (climbing, lateral regimes, steering, cancel, preemption) is tested with the
real sim and mocap nodes in test_with_sim.py; the fake backend can also withhold DONE, keep the
motors disabled or publish no head pose.
"""
from __future__ import annotations

import math

import pytest

from trident_common import names
from trident_common_ros import qos

DEG = math.pi / 180
WAIT = ('--ros-args', '-p', 'input_wait:=15.0')


@pytest.fixture
def client(make_node, executor):
    from rclpy.action import ActionClient

    from trident_msgs.action import Steer
    from trident_msgs.msg import GaitPulse, GaitState
    from trident_msgs.srv import SetGait

    node = make_node('gait_test_client')
    executor.add_node(node)
    node.pulses, node.states = [], []
    node.create_subscription(GaitPulse, names.GAIT_PULSE, node.pulses.append, qos.COMMAND)
    node.create_subscription(GaitState, names.GAIT_STATE, node.states.append, qos.EVENTS)
    node.set_gait = node.create_client(SetGait, names.SET_GAIT)
    node.steer = ActionClient(node, Steer, names.STEER)
    return node


def start_gait(processes, client, executor, spin, *args):
    proc = processes.start('trident_gait', 'gait_node', *(args or WAIT))
    assert spin(executor, lambda: client.set_gait.service_is_ready()
                and client.steer.server_is_ready(), 20.0), processes.output(proc)
    return proc


def call(executor, spin, client, timeout=5.0, **fields):
    from trident_msgs.srv import SetGait

    future = client.set_gait.call_async(SetGait.Request(**fields))
    assert spin(executor, future.done, timeout)
    return future.result()


def wait_idle(executor, spin, client, backend, timeout):
    """Wait until the backend has no pulse queued or running and gait_state says idle."""
    return spin(executor, lambda: backend.current is None and not backend.queue
                and client.states and client.states[-1].mode == 'idle', timeout)


def steer(executor, spin, client, target, obstacles=(), tolerance=0.0, timeout=30.0,
          feedback=None):
    from geometry_msgs.msg import Point

    from trident_msgs.action import Steer
    from trident_msgs.msg import Obstacle

    goal = Steer.Goal(target=Point(x=target[0], y=target[1]), tolerance=tolerance,
                      obstacles=[Obstacle(x_min=o[0], y_min=o[1], x_max=o[2], y_max=o[3])
                                 for o in obstacles])
    future = client.steer.send_goal_async(goal, feedback_callback=feedback)
    assert spin(executor, future.done, 5.0)
    handle = future.result()
    assert handle.accepted
    return handle


def result_of(executor, spin, handle, timeout):
    future = handle.get_result_async()
    assert spin(executor, future.done, timeout), 'no steer result in time'
    return future.result()


def test_stop_ends_an_open_ended_gait_after_the_current_pulse(
        processes, client, executor, spin, fake_backend):
    from trident_msgs.srv import SetGait

    backend = fake_backend()
    start_gait(processes, client, executor, spin)
    assert call(executor, spin, client, regime=SetGait.Request.REGIME_VERTICAL).accepted
    assert spin(executor, lambda: len(backend.received) >= 3, 10.0)
    stop = call(executor, spin, client, regime=SetGait.Request.REGIME_STOP)
    assert stop.accepted and 'after the current pulse' in stop.message
    sent = len(backend.received)
    assert wait_idle(executor, spin, client, backend, 5.0)
    spin(executor, lambda: False, 0.5)
    assert len(backend.received) <= sent + 1


def test_steer_is_refused_without_a_head_pose(processes, client, executor, spin, fake_backend):
    from action_msgs.msg import GoalStatus

    backend = fake_backend(mocap=False)
    start_gait(processes, client, executor, spin, '--ros-args', '-p', 'input_wait:=2.0')
    res = result_of(executor, spin, steer(executor, spin, client, (0.0, 0.3)), 20.0)
    assert res.status == GoalStatus.STATUS_ABORTED
    assert 'mocap stale: no head pose on /trident/head_pose for ever' in res.result.message
    assert backend.received == []


def test_pulse_never_reported_done_times_out(processes, client, executor, spin, fake_backend):
    backend = fake_backend(answer=False)
    start_gait(processes, client, executor, spin, *WAIT, '-p', 'pulse_timeout_margin:=0.2',
               '-p', 'pulse_timeout_factor:=1.0')
    res = result_of(executor, spin, steer(executor, spin, client, (0.0, 0.3)), 10.0)
    assert 'timed out' in res.result.message and not res.result.reached
    assert len(backend.received) == 1


def test_parameters_are_validated_and_change_the_gait(
        processes, client, executor, spin, fake_backend):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from trident_msgs.srv import SetGait

    fake_backend()
    start_gait(processes, client, executor, spin, *WAIT)
    params = AsyncParameterClient(client, 'gait_node')
    assert spin(executor, params.services_are_ready, 10.0)

    def set_(name, value):
        future = params.set_parameters([Parameter(name, value=value)])
        assert spin(executor, future.done, 5.0)
        return future.result().results[0]

    bad = set_('model_source', 'guesswork')
    assert not bad.successful and "model_source 'guesswork'" in bad.reason
    missing = set_('displacement_table', '/nonexistent/table.yaml')
    assert not missing.successful and 'not found' in missing.reason
    assert not set_('pulse_rate', 50.0).successful  # beyond the descriptor's range
    assert set_('pulse_rate', 0.5).successful
    res = call(executor, spin, client, regime=SetGait.Request.REGIME_VERTICAL, pulses=1)
    assert res.accepted, res.message
    p = res.effective_pulse
    period = p.gamma_max / abs(p.omega_c) + p.gamma_max / p.omega_e + p.rest_time
    assert period == pytest.approx(1 / 0.5)
