"""Idle CPU of gait_node: InlineGroupExecutor against rclpy's MultiThreadedExecutor.

A sim_node (MotorState at 200 Hz) and a mocap_node (head poses at 100 Hz) feed two gait nodes
that run side by side in the same window, so both see the same machine load: the shipped one
(inputs and timer inline, requests in worker threads) and the baseline (every callback handed
to rclpy's MultiThreadedExecutor, as before). CPU is user+system time per wall second.

    python bench/bench_gait_node_cpu.py [--seconds 10] [--rounds 3]
"""
from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import subprocess
import sys
import time

import psutil

ROOT = pathlib.Path(__file__).resolve().parents[1]
GAIT = """
import sys, rclpy
from rclpy.executors import MultiThreadedExecutor
from trident_gait.executor import InlineGroupExecutor
from trident_gait.gait_node import GaitNode
rclpy.init(args=['--ros-args', '-r', '__node:=' + sys.argv[1]])
node = GaitNode()
ex = InlineGroupExecutor(node.io) if sys.argv[1] == 'gait_inline' else \\
    MultiThreadedExecutor(num_threads=8)
ex.add_node(node)
try:
    ex.spin()
except KeyboardInterrupt:
    pass
"""


def exe(package: str, name: str) -> list[str]:
    return [sys.executable, str(ROOT / 'install' / package / 'lib' / package / name)]


def cpu_seconds(proc: psutil.Process) -> float:
    t = proc.cpu_times()
    return t.user + t.system


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--rounds', type=int, default=3)
    opts = ap.parse_args()
    env = {**os.environ, 'ROS_DOMAIN_ID': os.environ.get('BENCH_DOMAIN_ID', '97'),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    quiet = {'stdout': subprocess.DEVNULL, 'stderr': subprocess.DEVNULL, 'env': env}
    feeds = [subprocess.Popen(exe('trident_sim', 'sim_node'), **quiet),
             subprocess.Popen(exe('trident_mocap', 'mocap_node'), **quiet)]
    gaits = {name: subprocess.Popen([sys.executable, '-c', GAIT, name], **quiet)
             for name in ('gait_inline', 'gait_multithreaded')}
    try:
        time.sleep(8.0)  # start-up and discovery
        ps = {name: psutil.Process(p.pid) for name, p in gaits.items()}
        feed_ps = [psutil.Process(p.pid) for p in feeds]
        share: dict[str, list[float]] = {name: [] for name in gaits}
        feed_share = []
        for _ in range(opts.rounds):
            before = {name: cpu_seconds(p) for name, p in ps.items()}
            feed_before = sum(cpu_seconds(p) for p in feed_ps)
            t0 = time.monotonic()
            time.sleep(opts.seconds)
            wall = time.monotonic() - t0
            for name, p in ps.items():
                share[name].append((cpu_seconds(p) - before[name]) / wall)
            feed_share.append((sum(cpu_seconds(p) for p in feed_ps) - feed_before) / wall)
        if any(p.poll() is not None for p in [*feeds, *gaits.values()]):
            print('a node exited during the run', file=sys.stderr)
            return 1
    finally:
        for p in [*gaits.values(), *feeds]:
            p.terminate()
        for p in [*gaits.values(), *feeds]:
            p.wait(10)
    inline = statistics.median(share['gait_inline'])
    multi = statistics.median(share['gait_multithreaded'])
    print(f'idle gait_node CPU, median of {opts.rounds} x {opts.seconds:g} s '
          f'(load {os.getloadavg()[0]:.1f}, sim+mocap feeds {statistics.median(feed_share):.0%})')
    print(f'  InlineGroupExecutor (shipped)     {inline:6.1%} of a core')
    print(f'  MultiThreadedExecutor (baseline)  {multi:6.1%} of a core')
    print(f'  baseline / shipped                {multi / inline:6.1f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())
