"""The demo end to end: every output is written and the goal is reached on the sim."""
from __future__ import annotations

import csv
import pathlib
import subprocess
import sys

import pytest
import yaml

from trident_common import names
from trident_common.names import absolute as topic  # bags and the graph: absolute names

ROOT = pathlib.Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def test_demo_reaches_the_goal_and_writes_bag_plots_and_summary(ros_domain, tmp_path):
    out = tmp_path / 'demo'
    exe = ROOT / 'install/trident_bringup/lib/trident_bringup/demo'
    run = subprocess.run([sys.executable, str(exe), '--out', str(out), '--goal', '0', '0.14',
                          '--no-obstacle', '--timeout', '40'],
                         capture_output=True, text=True, timeout=150)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    for step in ('$ ros2 run trident_bringup bringup --backend sim --record',
                 '$ ros2 run trident_gait steer --goal 0 0.14',
                 '$ ros2 run trident_mocap analyze', 'steer: reached'):
        assert step in run.stdout
    summary = (out / 'summary.md').read_text()
    assert '- result: REACHED' in summary and 'motors disabled at the end: yes' in summary
    for name in ('head_path.png', 'jumps.png', 'analysis/jumps.csv', 'logs/sim_node.log'):
        assert (out / name).stat().st_size > 0, name
    meta = yaml.safe_load((out / 'bag/metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts[topic(names.JUMP_METRICS)] >= 1 and counts[topic(names.HEAD_POSE)] > 100
    with (out / 'analysis/jumps.csv').open() as f:
        assert len(list(csv.DictReader(f))) == counts[topic(names.JUMP_METRICS)]
    assert f'| {topic(names.JUMP_METRICS)} | {counts[topic(names.JUMP_METRICS)]} |' in summary
