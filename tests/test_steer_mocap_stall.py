"""Steering holds while mocap_node is stalled 0.7 s about once a second (a starved process).

The short form of ``bench/bench_steer_robustness.py``'s mocap_node stall condition: the sim
bringup at the demo's real_time_factor 2, mocap_node stopped with SIGSTOP for 0.7 s every
second, one steered goal. A node whose inputs cost more than the 30 % of a core it gets falls
further behind with every stall until the closed loop gives up ("mocap stale"); sized to what it
needs (docs/contract.md#what-each-node-receives) it catches up within each run.
"""
from __future__ import annotations

import os
import pathlib
import re
import signal
import subprocess
import sys
import threading
import time

import pytest

from trident_bringup.motors import set_motors

ROOT = pathlib.Path(__file__).resolve().parents[1]
STALL = 0.7  # [s] SIGSTOP, then
RUN = 0.3  # [s] SIGCONT, and again

pytestmark = pytest.mark.slow


def _stall(pid: int, stop: threading.Event, count: list[int]) -> None:
    while not stop.is_set():
        os.kill(pid, signal.SIGSTOP)
        try:
            stop.wait(STALL)
        finally:
            os.kill(pid, signal.SIGCONT)
        count[0] += 1
        stop.wait(RUN)


def test_a_goal_is_reached_with_mocap_node_stalled_most_of_each_second(processes, tmp_path):
    proc = processes.start('trident_bringup', 'bringup', '--real-time-factor', '2',
                           '--log-dir', str(tmp_path / 'logs'))
    deadline = time.monotonic() + 60.0
    while 'bringup: running' not in processes.output(proc):
        assert proc.poll() is None and time.monotonic() < deadline, processes.output(proc)
        time.sleep(0.1)  # polling a process's output: nothing to block on
    print(set_motors(True, timeout=40.0))
    started = re.search(r'started trident_mocap/mocap_node \(pid (\d+)\)', processes.output(proc))
    pid = int(started.group(1))
    steer = ROOT / 'install' / 'trident_gait' / 'lib' / 'trident_gait' / 'steer'
    stop, stalls = threading.Event(), [0]
    staller = threading.Thread(target=_stall, args=(pid, stop, stalls), daemon=True)
    staller.start()
    try:
        run = subprocess.run([sys.executable, str(steer), '--goal', '0.15', '0.25',
                              '--relative', '--tolerance', '0.03', '--timeout', '90'],
                             capture_output=True, text=True, timeout=150)
    finally:
        stop.set()
        staller.join(5.0)
    assert stalls[0] >= 3, 'mocap_node was not stalled'
    assert run.returncode == 0 and 'steer: reached' in run.stdout, run.stdout + run.stderr
