"""Two simulated robots in two namespaces on one ROS domain, steered at once, no cross-talk."""
from __future__ import annotations

import math
import pathlib
import re
import signal
import subprocess
import sys

from geometry_msgs.msg import PoseStamped
import pytest
from tf2_msgs.msg import TFMessage

from trident_bringup.motors import set_motors
from trident_common import names
from trident_common_ros import qos
from trident_msgs.msg import GaitPulse

ROOT = pathlib.Path(__file__).resolve().parents[1]
GOALS = {'r1': (0.0, 0.14), 'r2': (0.0, 0.21)}  # [m]: two and three vertical jumps

pytestmark = pytest.mark.slow


def _steer(ns: str, goal: tuple[float, float]) -> subprocess.Popen:
    exe = ROOT / 'install' / 'trident_gait' / 'lib' / 'trident_gait' / 'steer'
    return subprocess.Popen([sys.executable, str(exe), '--goal', *map(str, goal), '--timeout',
                             '40', '--ros-args', '-r', f'__ns:=/{ns}'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_two_namespaced_robots_reach_their_own_goals_at_once(processes, make_node, executor,
                                                             spin, tmp_path):
    bringups = {ns: processes.start('trident_bringup', 'bringup', '--backend', 'sim',
                                    '--namespace', ns, '--log-dir', str(tmp_path / ns))
                for ns in GOALS}
    node = make_node('two_robots_probe')
    executor.add_node(node)
    poses: dict[str, list[PoseStamped]] = {ns: [] for ns in GOALS}
    pulses: dict[str, list[GaitPulse]] = {ns: [] for ns in GOALS}
    frames: set[str] = set()
    for ns in GOALS:
        node.create_subscription(PoseStamped, names.absolute(names.HEAD_POSE, ns),
                                 poses[ns].append, qos.TELEMETRY)
        node.create_subscription(GaitPulse, names.absolute(names.GAIT_PULSE, ns),
                                 pulses[ns].append, qos.COMMAND)
    node.create_subscription(TFMessage, names.TF, lambda m: frames.update(
        t.child_frame_id for t in m.transforms), qos.TF)
    # both start: the one-backend check looks only within each namespace
    assert spin(executor, lambda: all('bringup: running' in processes.output(p)
                                      for p in bringups.values()), 90.0), {
        ns: processes.output(p) for ns, p in bringups.items()}
    for ns in GOALS:
        print(set_motors(True, timeout=40.0, namespace=f'/{ns}'))
    steers = {ns: _steer(ns, goal) for ns, goal in GOALS.items()}  # at the same time
    assert spin(executor, lambda: all(p.poll() is not None for p in steers.values()), 60.0)
    sent = {}
    for ns, proc in steers.items():
        out = proc.stdout.read()
        assert proc.returncode == 0 and 'steer: reached' in out, f'{ns}: {out}'
        sent[ns] = int(re.findall(r'(\d+) pulses', out)[-1])
    def near_goal(ns: str) -> bool:
        head = poses[ns][-1].pose.position
        return math.hypot(head.x - GOALS[ns][0], head.y - GOALS[ns][1]) < 0.06

    # the steer CLIs saw the goal reached; this test's own subscription may lag behind them
    assert spin(executor, lambda: all(poses[ns] and near_goal(ns) for ns in GOALS), 20.0), {
        ns: poses[ns][-1].pose.position if poses[ns] else None for ns in GOALS}
    # each robot's topic carried exactly the pulses its own steer goal sent
    assert {ns: len(p) for ns, p in pulses.items()} == sent
    # nothing leaked into the root namespace; frames are per robot
    topics = {t for t, _ in node.get_topic_names_and_types()}
    assert not {names.absolute(n) for n in (names.JOINT_STATES, names.HEAD_POSE,
                                            names.GAIT_PULSE)} & topics
    assert {'r1/head', 'r2/head', 'r1/link2', 'r2/link2'} <= frames
    assert not frames & {'head', 'link2', 'head_truth'}
    for proc in bringups.values():
        proc.send_signal(signal.SIGINT)
    for proc in bringups.values():
        assert proc.wait(60) == 0, processes.output(proc)
        assert 'motors: motors disabled' in processes.output(proc)
