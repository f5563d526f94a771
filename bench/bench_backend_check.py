"""The "another backend" check: discovery of a running backend, and bringup start to ready.

Run: python bench/bench_backend_check.py [--probes 15] [--starts 3] [--quick]

1. Discovery: a sim_node runs in a namespace; each of ``--probes`` fresh processes creates a
   probe node and times, from its rclpy.init, until it sees that node's ``trident/enable``
   server. This bounds the DDS check's discovery window (trident_bringup.backend_check).
2. Start to ready, ``--starts`` times each, alternated: from launch until the ``bringup:
   running`` line of ``bringup --backend sim --namespace N`` (the check beside the start-up:
   every process at once, ready once our claim is in and the window has passed), against the
   baseline in the same run: the former sequence (:data:`OLD_BRINGUP`: the probe, the passive
   nodes, the 4 s window, only then the backend, mocap and gait, ready once our server is seen),
   run from the same library pieces.

Own ROS domain per run (ROS_DOMAIN_ID from the pid), localhost discovery, as the tests.

Oracle (benchcheck.py): every probe discovers the running backend (within its 20 s), and every
start of either sequence reaches ``bringup: running``. The times and their ratio are
informative.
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

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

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
print(time.monotonic() - t0 if node.count_services({NS + '/trident/enable'!r}) else 'nan')
"""
OLD_BRINGUP = f"""
import signal
import time
import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from trident_bringup.backend_check import DISCOVERY_WINDOW
from trident_bringup.description import BringupOptions, describe
from trident_bringup.launcher import Bringup
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
ctx = Context()
rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
probe = rclpy.create_node('trident_backend_probe', context=ctx, namespace={NS!r})
t0 = time.monotonic()
specs = describe(BringupOptions(namespace={NS[1:]!r}))
acting = {{'trident_sim', 'trident_mocap', 'trident_gait'}}
bringup = Bringup(specs, report=lambda text: print(text, flush=True))
bringup.start([s for s in specs if s.package not in acting])
while time.monotonic() - t0 < DISCOVERY_WINDOW:
    assert not probe.count_services({NS + '/trident/enable'!r})
    time.sleep(0.02)
bringup.start([s for s in specs if s.package in acting])
while probe.count_services({NS + '/trident/enable'!r}) != 1:
    time.sleep(0.02)
print('bringup: running', flush=True)
while not stop:
    time.sleep(0.1)
bringup.stop()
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


def start_to_ready(cmd: list[str]) -> float:
    """Start a bringup, return the seconds until it prints that it runs; stop it."""
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    ready = float('nan')
    for line in proc.stdout:
        if line.startswith('bringup: running'):
            ready = time.monotonic() - t0
            break
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=60)
    return ready


def median_line(label: str, times: list[float]) -> str:
    """Return ``label: median (min, max)``."""
    times = sorted(times)
    return (f'{label}, {len(times)} starts: median {statistics.median(times):.2f} s '
            f'(min {times[0]:.2f}, max {times[-1]:.2f})')


def main() -> int:
    """Print both figures."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--probes', type=int, default=15)
    p.add_argument('--starts', type=int, default=3)
    add_quick_flag(p, '3 probes, 1 start of each sequence')
    ns = p.parse_args()
    if ns.quick:
        ns.probes, ns.starts = 3, 1
    oracle = Oracle('bench_backend_check')
    os.environ['ROS_DOMAIN_ID'] = str(150 + os.getpid() % 80)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    probed = discovery(ns.probes)
    found = sorted(t for t in probed if not math.isnan(t)) or [math.nan]
    oracle.at_least('every probe discovered the backend', len(probed) - sum(map(math.isnan,
                    probed)), ns.probes, 'probes')
    print(f'discovery of a running backend by a fresh probe (from rclpy.init), {len(found)} '
          f'probes: median {statistics.median(found):.2f} s, max {found[-1]:.2f} s, over 1 s: '
          f'{sum(t > 1.0 for t in found)}')
    new_cmd = [sys.executable, exe('trident_bringup', 'bringup'), '--backend', 'sim',
               '--namespace', NS[1:]]
    old_cmd = [sys.executable, '-c', OLD_BRINGUP]
    old, new = [], []
    for _ in range(ns.starts):  # alternated: both see the same load
        old.append(start_to_ready(old_cmd))
        new.append(start_to_ready(new_cmd))
    print(median_line('bringup start to ready, former sequence (window before the backend)', old))
    print(median_line('bringup start to ready, check beside the start-up', new))
    print(f'new / former = {statistics.median(new) / statistics.median(old):.2f}; load average '
          f'{os.getloadavg()[0]:.1f}')
    for label, times in (('former sequence', old), ('check beside the start-up', new)):
        oracle.at_least(f'every start reached "bringup: running" ({label})',
                        sum(not math.isnan(t) for t in times), ns.starts, 'starts')
    oracle.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
