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
    # idle (the job has ended): nothing more is sent; the pulse in flight at STOP may finish
    assert len(backend.received) <= sent + 1
    # the state names the last pulse sent, with the stamp it went out with
    last = client.states[-1].last_pulse
    assert last.id == backend.received[-1].id
    assert last.header.stamp.sec > 0 and client.pulses[-1].header.stamp == last.header.stamp


def test_steer_is_refused_without_a_head_pose(processes, client, executor, spin, fake_backend):
    from action_msgs.msg import GoalStatus

    backend = fake_backend(mocap=False)
    start_gait(processes, client, executor, spin, '--ros-args', '-p', 'mocap_grace:=1.5')
    res = result_of(executor, spin, steer(executor, spin, client, (0.0, 0.3)), 20.0)
    assert res.status == GoalStatus.STATUS_ABORTED
    assert res.result.message.startswith('mocap stale: no new head pose on /trident/head_pose '
                                         'for 1.')
    assert res.result.message.endswith('longer than the grace period mocap_grace = 1.5 s')
    # never seen: the result says so instead of claiming the head is at the origin
    assert math.isnan(res.result.final_position.y) and math.isnan(res.result.error)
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


# Timing-bound on purpose: the requirement is an exit within 1 s of the signal.
@pytest.mark.timing
@pytest.mark.parametrize('signum', [2, 15])  # SIGINT (Ctrl-C) and SIGTERM (ros2 launch, systemd)
def test_a_signal_during_a_goal_ends_the_node_within_a_second_with_the_goal_ended(
        processes, client, executor, spin, fake_backend, signum):
    """The goal ends (aborted, saying why), no further pulse goes out, the exit code is 0."""
    import time

    from action_msgs.msg import GoalStatus

    backend = fake_backend(speed_up=1.0)  # a pulse takes 0.77 s: the signal lands mid-goal
    proc = start_gait(processes, client, executor, spin)
    handle = steer(executor, spin, client, (0.0, 0.6))
    # ask for the result at once, so the request has reached the node before the signal does
    result = handle.get_result_async()
    assert spin(executor, lambda: backend.received, 10.0), processes.output(proc)
    sent = len(backend.received)
    t0 = time.monotonic()
    proc.send_signal(signum)
    proc.wait(5.0)  # the result, sent on the way out, waits in the client's reader meanwhile
    took = time.monotonic() - t0
    assert proc.returncode == 0, processes.output(proc)
    assert took < 1.0, f'gait_node took {took:.2f} s to exit'
    assert 'Traceback' not in processes.output(proc)
    assert 'never retrieved' not in processes.output(proc)
    assert spin(executor, result.done, 5.0), processes.output(proc)
    assert result.result().status == GoalStatus.STATUS_ABORTED
    assert result.result().result.message == 'canceled: the gait node is shutting down'
    assert len(backend.received) == sent  # nothing was sent on the way out
