"""CPU of gait_node under the stock rclpy executors, and what an awaited future costs each.

1. Idle node: a sim_node (MotorState at 200 Hz) and a mocap_node (head poses at 100 Hz) feed
   three gait nodes side by side in the same window, so all see the same machine load: the
   shipped one (``SingleThreadedExecutor``; every callback returns at once, the service and the
   action await futures), ``MultiThreadedExecutor`` and ``rclpy.experimental.EventsExecutor``.
2. A goal in progress: a coroutine awaiting a future for 2 s, as the Steer action does for the
   whole goal, on each executor alone (CPU of the process, and the wake-up latency).

CPU is user+system time per wall second.

Oracle (benchcheck.py): every node stays up through the window, each gait node is fed (it
uses CPU), and on every executor the awaited future wakes the coroutine. The CPU figures and
their ratios are informative.

    python bench/bench_gait_node_cpu.py [--seconds 10] [--rounds 3] [--quick]
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import signal
import statistics
import subprocess
import sys
import time

import psutil

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXECUTORS = ('single', 'multithreaded', 'events')
GAIT = """
import sys, rclpy
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from trident_gait.gait_node import GaitNode
rclpy.init(args=['--ros-args', '-r', '__node:=gait_' + sys.argv[1]])
node = GaitNode()
ex = {'single': SingleThreadedExecutor, 'multithreaded': MultiThreadedExecutor,
      'events': EventsExecutor}[sys.argv[1]]()
ex.add_node(node)
try:
    ex.spin()
except KeyboardInterrupt:
    pass
"""
AWAIT = """
import sys, time
import rclpy
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.task import Future
rclpy.init()
node = rclpy.create_node('await_bench')
ex = {'single': SingleThreadedExecutor, 'multithreaded': MultiThreadedExecutor,
      'events': EventsExecutor}[sys.argv[1]]()
ex.add_node(node)
future, woke = Future(), []
async def goal():
    await future
    woke.append(time.monotonic())
ex.create_task(goal)
def finish():
    timer.cancel()
    woke.append(time.monotonic())
    future.set_result(True)
timer = node.create_timer(2.0, finish)
c0, t0 = time.process_time(), time.monotonic()
while time.monotonic() - t0 < 2.2:
    ex.spin_once(timeout_sec=0.05)
cpu = (time.process_time() - c0) / (time.monotonic() - t0)
print(f'{cpu:.4f} {woke[1] - woke[0] if len(woke) == 2 else float("nan"):.6f}')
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
    add_quick_flag(ap, '1 round of 3 s')
    opts = ap.parse_args()
    if opts.quick:
        opts.seconds, opts.rounds = 3.0, 1
    oracle = Oracle('bench_gait_node_cpu')
    env = {**os.environ, 'ROS_DOMAIN_ID': os.environ.get('BENCH_DOMAIN_ID', '97'),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    quiet = {'stdout': subprocess.DEVNULL, 'stderr': subprocess.DEVNULL, 'env': env}
    feeds = [subprocess.Popen(exe('trident_sim', 'sim_node'), **quiet),
             subprocess.Popen(exe('trident_mocap', 'mocap_node'), **quiet)]
    gaits = {name: subprocess.Popen([sys.executable, '-c', GAIT, name], **quiet)
             for name in EXECUTORS}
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
        exited = [name for name, p in (('sim_node', feeds[0]), ('mocap_node', feeds[1]),
                                       *((f'gait_node ({n})', p) for n, p in gaits.items()))
                  if p.poll() is not None]
        if not oracle.check('every node up through the window', not exited,
                            f'exited: {", ".join(exited)}' if exited else 'all 5'):
            oracle.finish()
    finally:
        for p in [*gaits.values(), *feeds]:
            p.send_signal(signal.SIGINT)
        for p in [*gaits.values(), *feeds]:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:  # EventsExecutor.spin can miss the shutdown
                p.kill()
                p.wait()
    idle = {name: statistics.median(v) for name, v in share.items()}
    print(f'1. idle gait_node CPU, median of {opts.rounds} x {opts.seconds:g} s '
          f'(load {os.getloadavg()[0]:.1f}, sim+mocap feeds {statistics.median(feed_share):.0%})')
    for name in EXECUTORS:
        print(f'  {name:14s} {idle[name]:6.1%} of a core   ({idle[name] / idle["single"]:.2f}x '
              'the shipped SingleThreadedExecutor)')
    idle_ones = [name for name in EXECUTORS if idle[name] <= 0.0]
    oracle.check('every gait node is fed (uses CPU)', not idle_ones,
                 f'no CPU: {", ".join(idle_ones)}' if idle_ones else 'all 3')
    print('2. a coroutine awaiting a future for 2 s (the Steer action during a goal), median of '
          f'{opts.rounds}')
    for name in EXECUTORS:
        runs = [subprocess.run([sys.executable, '-c', AWAIT, name], capture_output=True,
                               text=True, env=env, check=True).stdout.split()
                for _ in range(opts.rounds)]
        cpu = statistics.median(float(r[0]) for r in runs)
        wake = statistics.median(float(r[1]) for r in runs)
        print(f'  {name:14s} {cpu:6.1%} of a core while waiting, woken {wake * 1e3:.2f} ms '
              'after the future completed')
        woke = sum(not math.isnan(float(r[1])) for r in runs)
        oracle.at_least(f'{name}: the awaited future woke the coroutine', woke, len(runs),
                        'runs')
    oracle.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
