"""The "another backend" check: discovery of a running backend, and bringup start to ready.

Run: python bench/bench_backend_check.py [--probes 15] [--starts 3]

1. Discovery: a sim_node runs in a namespace; each of ``--probes`` fresh processes creates a
   probe node and times, from its rclpy.init, until it sees that node's ``trident/enable``
   server. This bounds the DDS check's listening window (trident_bringup.backend_check).
2. Start to ready: ``bringup --backend sim --namespace N`` from launch to its ``bringup:
   running`` line (printed once its own backend serves and the check is done), ``--starts``
   times. Baseline in the same run: the old check alone, a 5 s ``wait_for_service`` that every
   start paid before it started anything.

Own ROS domain per run (ROS_DOMAIN_ID from the pid), localhost discovery, as the tests.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import signal
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
NS = f'/bench_check_{os.getpid()}'
PROBE = f"""
import time
import rclpy
from rclpy.context import Context
t0 = time.monotonic()
ctx = Context()
rclpy.init(context=ctx)
node = rclpy.create_node('bench_probe', context=ctx)
while not node.count_services({NS + '/trident/enable'!r}) and time.monotonic() - t0 < 20:
    time.sleep(0.005)
print(time.monotonic() - t0)
"""
OLD_CHECK = f"""
import time
import rclpy
from rclpy.context import Context
from std_srvs.srv import SetBool
ctx = Context()
rclpy.init(context=ctx)
node = rclpy.create_node('bench_probe', context=ctx, namespace={NS!r})
t0 = time.monotonic()
node.create_client(SetBool, 'trident/enable').wait_for_service(timeout_sec=5.0)
print(time.monotonic() - t0)
"""


def exe(package: str, name: str) -> str:
    """Return an installed executable."""
    return str(ROOT / 'install' / package / 'lib' / package / name)


def run_python(code: str) -> float:
    """Run ``code`` in a fresh interpreter; return the number it prints."""
    return float(subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                                check=True).stdout.split()[-1])


def discovery(probes: int) -> list[float]:
    """Time fresh probes until they see a running sim_node's server."""
    sim = subprocess.Popen([sys.executable, exe('trident_sim', 'sim_node'), '--ros-args', '-r',
                            f'__ns:={NS}'], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    try:
        run_python(PROBE)  # until the sim serves
        return [run_python(PROBE) for _ in range(probes)]
    finally:
        sim.send_signal(signal.SIGINT)
        sim.wait(30)


def start_to_ready() -> float:
    """Start bringup, return the seconds until it prints that it runs; stop it."""
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, exe('trident_bringup', 'bringup'), '--backend',
                             'sim', '--namespace', NS[1:]], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    ready = float('nan')
    for line in proc.stdout:
        if line.startswith('bringup: running'):
            ready = time.monotonic() - t0
            break
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    return ready


def main() -> int:
    """Print both figures."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--probes', type=int, default=15)
    p.add_argument('--starts', type=int, default=3)
    ns = p.parse_args()
    os.environ['ROS_DOMAIN_ID'] = str(150 + os.getpid() % 80)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    found = sorted(discovery(ns.probes))
    print(f'discovery of a running backend by a fresh probe (from rclpy.init), {len(found)} '
          f'probes: median {statistics.median(found):.2f} s, max {found[-1]:.2f} s, over 1 s: '
          f'{sum(t > 1.0 for t in found)}')
    old = run_python(OLD_CHECK)
    starts = sorted(start_to_ready() for _ in range(ns.starts))
    new = statistics.median(starts)
    print(f'bringup start to ready, {len(starts)} starts: median {new:.2f} s '
          f'(min {starts[0]:.2f}, max {starts[-1]:.2f})')
    print(f'baseline, the old fixed check alone (before anything started): {old:.2f} s; '
          f'ready / old check = {new / old:.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
