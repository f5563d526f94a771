"""gait_node over DDS with the real backends: trident_sim sim_node and trident_mocap mocap_node.

The sim runs three times faster than real time (a rate this 2-core machine sustains with mocap
processing every frame); the gait node only reacts to PulseStatus and the head pose.
"""
from __future__ import annotations

import math

import pytest

from trident_common import names
from trident_common_ros import qos
from trident_common_ros.services import call_idempotent

DEG = math.pi / 180
SIM_ARGS = ('--ros-args', '-p', 'real_time_factor:=3.0')
# The sim at 3x publishes /clock and stamps with it: the gait node must follow that clock.
GAIT_ARGS = ('--ros-args', '-p', 'input_wait:=15.0', '-p', 'use_sim_time:=true')


def stamp(msg) -> float:
    """Return a message's header stamp [s] (the sim's clock for every node here)."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class Robot:
    """sim_node + mocap_node + gait_node as processes, and a client node in the test."""

    def __init__(self, processes, node, executor, spin) -> None:
        from geometry_msgs.msg import PoseStamped
        from rclpy.action import ActionClient
        from std_srvs.srv import SetBool

        from trident_msgs.action import Steer
        from trident_msgs.msg import GaitPulse, GaitState, MotorState
        from trident_msgs.srv import SetGait

        self.processes, self.node, self.executor, self.spin = processes, node, executor, spin
        self.procs = [processes.start('trident_sim', 'sim_node', *SIM_ARGS),
                      processes.start('trident_mocap', 'mocap_node'),
                      processes.start('trident_gait', 'gait_node', *GAIT_ARGS)]
        self.poses, self.pulses, self.states, self.motor = [], [], [], []
        node.create_subscription(PoseStamped, names.HEAD_POSE, self.poses.append, qos.TELEMETRY)
        node.create_subscription(GaitPulse, names.GAIT_PULSE, self.pulses.append, qos.COMMAND)
        node.create_subscription(GaitState, names.GAIT_STATE, self.states.append, qos.EVENTS)
        node.create_subscription(MotorState, names.MOTOR_STATE, self.motor.append,
                                 qos.TELEMETRY)
        self.set_gait = node.create_client(SetGait, names.SET_GAIT)
        self.enable = node.create_client(SetBool, names.ENABLE)
        self.steer = ActionClient(node, Steer, names.STEER)
        assert spin(executor, lambda: self.set_gait.service_is_ready()
                    and self.enable.service_is_ready() and self.steer.server_is_ready()
                    and self.poses, 30.0), self.logs()
        reply = call_idempotent(self.enable, SetBool.Request(data=True),
                                lambda done, t: spin(executor, done, t), 10.0)
        assert reply is not None and reply.success, self.logs()
        assert spin(executor, lambda: self.motor and self.motor[-1].enabled, 10.0)
        # gait_node hears the same 200 Hz motor state; give it a few samples of 'enabled' too
        spin(executor, lambda: False, 0.3)

    def logs(self) -> str:
        return '\n'.join(self.processes.output(p)[-2000:] for p in self.procs)

    @property
    def head(self) -> tuple[float, float]:
        p = self.poses[-1].pose.position
        return p.x, p.y

    def head_at(self, t: float, timeout: float = 20.0) -> tuple[float, float]:
        """Head (x, y) of the last pose stamped at or before sim time ``t``.

        Waits for a pose stamped after ``t``: under load this process reads the poses late,
        so the last one to have arrived is not where the robot is.
        """
        assert self.spin(self.executor, lambda: self.poses and stamp(self.poses[-1]) > t,
                         timeout), self.logs()
        p = [q for q in self.poses if stamp(q) <= t][-1].pose.position
        return p.x, p.y

    def call(self, **fields):
        from trident_msgs.srv import SetGait

        future = self.set_gait.call_async(SetGait.Request(**fields))
        assert self.spin(self.executor, future.done, 20.0), self.logs()
        return future.result()

    def wait_idle(self, pulses: int, timeout: float) -> None:
        """Wait for ``pulses`` pulses and the gait node going idle again."""
        assert self.spin(self.executor, lambda: len(self.pulses) >= pulses and self.states
                         and self.states[-1].mode == 'idle', timeout), self.logs()

    def goal(self, target, obstacles=(), tolerance=0.0, feedback=None):
        from geometry_msgs.msg import Point

        from trident_msgs.action import Steer
        from trident_msgs.msg import Obstacle

        goal = Steer.Goal(target=Point(x=target[0], y=target[1]), tolerance=tolerance,
                          obstacles=[Obstacle(x_min=a, y_min=b, x_max=c, y_max=d)
                                     for a, b, c, d in obstacles])
        future = self.steer.send_goal_async(goal, feedback_callback=feedback)
        assert self.spin(self.executor, future.done, 10.0)
        assert future.result().accepted
        return future.result()

    def result(self, handle, timeout):
        future = handle.get_result_async()
        assert self.spin(self.executor, future.done, timeout), self.logs()
        return future.result()


@pytest.fixture
def robot(processes, make_node, executor, spin):
    node = make_node('gait_sim_test')
    executor.add_node(node)
    return Robot(processes, node, executor, spin)


def test_set_gait_vertical_climbs_with_alternating_lateral_motion(robot):
    x0, y0 = robot.head
    res = robot.call(regime=1, pulses=4)  # REGIME_VERTICAL
    assert res.accepted, res.message
    assert res.effective_pulse.gamma_max == pytest.approx(90 * DEG)
    robot.wait_idle(4, 60.0)
    # By stamps, not arrival: a loaded test process reads the poses in late bursts. The last
    # jump has landed 1 s of sim time after its pulse was issued (a pulse lasts < 0.5 s).
    end = stamp(robot.pulses[-1]) + 1.0
    assert robot.spin(robot.executor, lambda: stamp(robot.poses[-1]) > end, 20.0), robot.logs()

    def x_at(t: float) -> float:
        """Head x of the last pose stamped at or before ``t``."""
        return [p.pose.position.x for p in robot.poses if stamp(p) <= t][-1]

    # where each pulse started from (the previous jump is over by then), and the end
    xs_after_pulse = [x_at(stamp(p)) for p in robot.pulses] + [x_at(end)]
    x1, y1 = x_at(end), [p.pose.position.y for p in robot.poses if stamp(p) <= end][-1]
    assert y1 - y0 > 4 * 0.05, f'climbed only {y1 - y0:.3f} m'
    signs = [math.copysign(1, p.omega_c) for p in robot.pulses]
    assert signs == [1, -1, 1, -1]
    # lateral motion alternates: left after + pulses, right after - pulses
    steps = [b - a for a, b in zip(xs_after_pulse[1:], xs_after_pulse[2:], strict=False)]
    assert len(steps) >= 2
    assert all(s1 * s2 < 0 for s1, s2 in zip(steps, steps[1:], strict=False)), steps
    assert abs(x1 - x0) < 0.12


def test_lateral_left_moves_left_and_lateral_right_moves_right(robot):
    for regime, sign in ((2, -1), (3, 1)):  # REGIME_LATERAL_LEFT, REGIME_LATERAL_RIGHT
        sent = len(robot.pulses)
        res = robot.call(regime=regime, pulses=3)
        assert res.accepted, res.message
        assert res.effective_pulse.omega_c == pytest.approx(-sign * 2000 * DEG)
        robot.wait_idle(sent + 3, 60.0)
        # by stamps: from where the first pulse started to 1 s after going idle (landed)
        x0, y0 = robot.head_at(stamp(robot.pulses[sent]))
        x1, y1 = robot.head_at(stamp(robot.states[-1]) + 1.0)
        assert sign * (x1 - x0) > 3 * 0.02, f'regime {regime} moved {x1 - x0:+.3f} m'
        assert abs(y1 - y0) < 0.05  # lateral pulses barely climb (the 5 mm slip eats the rise)


def test_steer_cli_goes_around_an_obstacle_and_ends_inside_tolerance(robot):
    x0, y0 = robot.head
    target = (x0 + 0.1, y0 + 0.3)
    obstacle = (x0 - 0.05, y0 + 0.1, x0 + 0.15, y0 + 0.2)
    cli = robot.processes.start('trident_gait', 'steer', '--goal', '0.1', '0.3', '--relative',
                                '--tolerance', '0.05', '--obstacle', *map(str, obstacle),
                                '--timeout', '100', '--ros-args', '-r', '__node:=my_steer')
    assert robot.spin(robot.executor, lambda: cli.poll() is not None, 110.0), robot.logs()
    out = robot.processes.output(cli)
    assert cli.returncode == 0, out + robot.logs()
    assert 'steer: reached' in out
    # where the robot is by the poses' stamps: 0.5 s (sim) after gait_node went idle
    assert robot.spin(robot.executor, lambda: robot.states[-1].mode == 'idle'
                      and any(s.mode == 'steer' for s in robot.states), 20.0), robot.logs()
    end = stamp(robot.states[-1]) + 0.5
    assert math.dist(robot.head_at(end), target) <= 0.05 + 0.01
    heads = [(p.pose.position.x, p.pose.position.y) for p in robot.poses if stamp(p) <= end]
    # progress: one line per pulse, n of an estimated total, and no line per feedback message
    pulses = int(out.split(' pulses, ')[0].rsplit(' ', 1)[-1])
    lines = out.splitlines()
    assert [line.split(' of ')[0] for line in lines if line.startswith('pulse ')] == \
        [f'pulse {n}' for n in range(1, pulses + 1)], out
    assert all(' m left' in line for line in lines if line.startswith('pulse ')), out
    waits = [line for line in lines if 'waiting for' in line]
    assert all(line.startswith('stalled ') for line in waits), out  # a stall: one line
    a, b, c, d = obstacle
    assert not any(a <= x <= c and b <= y <= d for x, y in heads), 'head entered the obstacle'
    plan = next(s.segment for s in robot.states if s.mode == 'steer' and s.segment)
    assert 'shaped pulse' in plan, plan  # gait_node's default planner


def test_second_goal_preempts_the_first_and_cancel_stops_after_the_current_pulse(robot):
    from action_msgs.msg import GoalStatus

    x0, y0 = robot.head
    first = robot.goal((x0, y0 + 1.0))
    assert robot.spin(robot.executor, lambda: len(robot.pulses) >= 1, 30.0)
    feedback = []
    second = robot.goal((x0 - 0.1, y0 + 0.8), feedback=lambda m: feedback.append(m.feedback))
    res1 = robot.result(first, 20.0)
    assert res1.status == GoalStatus.STATUS_ABORTED
    assert 'preempted by a newer steer goal' in res1.result.message
    # the second goal drives the robot now
    preempted_at = len(robot.pulses)
    assert robot.spin(robot.executor, lambda: len(robot.pulses) >= preempted_at + 2, 30.0)
    assert robot.spin(robot.executor, lambda: feedback and feedback[-1].pulses_sent >= 1, 10.0)
    cancel = second.cancel_goal_async()
    assert robot.spin(robot.executor, cancel.done, 10.0)
    sent = len(robot.pulses)
    res2 = robot.result(second, 20.0)
    assert res2.status == GoalStatus.STATUS_CANCELED
    assert not res2.result.reached and 'canceled by the client' in res2.result.message
    robot.spin(robot.executor, lambda: False, 1.5)
    assert len(robot.pulses) <= sent + 1
    assert robot.states[-1].mode == 'idle'


def test_bad_requests_are_rejected_with_the_reason(robot):
    from action_msgs.msg import GoalStatus
    from std_srvs.srv import SetBool

    over = robot.call(regime=1, gamma_max=100 * DEG)
    assert not over.accepted and 'outside the joint limit' in over.message
    assert '90.0 deg' in over.message
    nan = robot.call(regime=4, gamma_max=math.nan)
    assert not nan.accepted and 'gamma_max is nan' in nan.message
    fast = robot.call(regime=4, omega_c=6000 * DEG)
    assert not fast.accepted and 'no-load speed' in fast.message
    unknown = robot.call(regime=42)
    assert not unknown.accepted and 'unknown regime 42' in unknown.message
    # a goal inside an obstacle: the steer CLI exits 1 with the reason
    x0, y0 = robot.head
    cli = robot.processes.start('trident_gait', 'steer', '--goal', '0', '0.3', '--relative',
                                '--obstacle', *map(str, (x0 - 0.1, y0 + 0.2, x0 + 0.1, y0 + 0.4)))
    assert robot.spin(robot.executor, lambda: cli.poll() is not None, 30.0)
    assert cli.returncode == 1
    assert 'NOT reached: goal' in robot.processes.output(cli)
    assert 'is inside obstacle 0' in robot.processes.output(cli)
    below = robot.result(robot.goal((x0, y0 - 0.3)), 10.0)
    assert below.status == GoalStatus.STATUS_ABORTED
    assert 'can only climb' in below.result.message
    # motors disabled: SetGait and steering are refused with the reason
    assert call_idempotent(robot.enable, SetBool.Request(data=False),
                           lambda done, t: robot.spin(robot.executor, done, t), 10.0)
    assert robot.spin(robot.executor, lambda: not robot.motor[-1].enabled, 10.0)
    robot.spin(robot.executor, lambda: False, 0.3)
    off = robot.call(regime=1)
    assert not off.accepted and 'motors disabled: call /trident/enable' in off.message
    refused = robot.result(robot.goal((x0, y0 + 0.3)), 10.0)
    assert refused.status == GoalStatus.STATUS_ABORTED
    assert 'motors disabled: call /trident/enable' in refused.result.message
    assert robot.pulses == []
