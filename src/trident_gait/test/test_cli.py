"""The steer and set_gait command-line tools as real processes over DDS."""
from __future__ import annotations

import math
import subprocess
import time

import pytest

from trident_gait.commander import steer_goal
from trident_gait.set_gait_cli import make_request
from trident_gait.set_gait_cli import parse_args as parse_set_gait
from trident_gait.steer_cli import parse_args as parse_steer


def gait_node(processes):
    # a loaded machine can take seconds to discover the backend: let requests wait for it
    return processes.start('trident_gait', 'gait_node', '--ros-args', '-p', 'input_wait:=15.0')


def wait(proc, timeout):
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        return None  # the caller's assertion reports the hang


def test_set_gait_cli_converts_degrees_to_si():
    req = make_request(parse_set_gait(['custom', '--pulses', '3', '--gamma-max-deg', '45',
                                       '--omega-c-deg', '-1200']))
    assert (req.regime, req.pulses) == (4, 3)
    assert req.gamma_max == pytest.approx(math.pi / 4)
    assert req.omega_c == pytest.approx(-1200 * math.pi / 180)


def test_steer_cli_parses_goals_and_obstacles_into_a_goal_message():
    args = parse_steer(['--goal', '0.1', '0.3', '--relative', '--obstacle', '0', '0.1', '0.2',
                        '0.2', '--obstacle', '-1', '1', '-0.5', '1.5', '--tolerance', '0.02'])
    assert args.relative
    goal = steer_goal((args.goal[0] + 0.5, args.goal[1] + 1.0), args.tolerance, args.obstacle)
    assert (goal.target.x, goal.target.y) == (pytest.approx(0.6), pytest.approx(1.3))
    # obstacles stay in the wall frame: a relative goal does not move them
    assert len(goal.obstacles) == 2 and goal.obstacles[1].y_max == 1.5
    assert goal.tolerance == 0.02


def test_steer_cli_rejects_an_inverted_obstacle(capsys):
    with pytest.raises(SystemExit):
        parse_steer(['--goal', '0', '0.3', '--obstacle', '1', '0', '0', '1'])
    assert 'need X0 <= X1' in capsys.readouterr().err


def test_set_gait_cli_runs_pulses_and_reports_rejections(processes, fake_backend):
    backend = fake_backend()
    gait_node(processes)
    ok = processes.start('trident_gait', 'set_gait', 'vertical', '--pulses', '3')
    assert wait(ok, 20.0) == 0, processes.output(ok)
    assert 'vertical: gamma_max 90.0 deg' in processes.output(ok)
    deadline = time.monotonic() + 10.0
    while len(backend.received) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(backend.received) == 3
    bad = processes.start('trident_gait', 'set_gait', 'lateral_left', '--gamma-max-deg', '120')
    assert wait(bad, 20.0) == 1
    assert 'rejected: gamma_max' in processes.output(bad)
    assert 'joint limit' in processes.output(bad)


def test_steer_cli_ctrl_c_cancels_the_goal(processes, fake_backend):
    backend = fake_backend(speed_up=5.0)
    gait_node(processes)
    proc = processes.start('trident_gait', 'steer', '--goal', '0.0', '0.6')
    deadline = time.monotonic() + 20.0
    while len(backend.received) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(backend.received) >= 2, processes.output(proc)
    rc = processes.stop(proc)
    assert rc == 130, processes.output(proc)
    sent = len(backend.received)
    assert 'canceled: canceled by the client' in processes.output(proc)
    # The goal has ended, so the gait node sends nothing more: once the pulse in flight is done
    # the backend stays idle with at most that one pulse added.
    deadline = time.monotonic() + 10.0
    while (backend.current is not None or backend.queue) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert backend.current is None and not backend.queue
    assert len(backend.received) <= sent + 1


def test_steer_cli_without_gait_node_exits_two(processes):
    proc = processes.start('trident_gait', 'steer', '--goal', '0', '0.3', '--server-timeout',
                           '1.0')
    assert wait(proc, 20.0) == 2
    assert 'no action server on /trident/steer' in processes.output(proc)
