"""Closed-loop steering under load, mocap latency and gaps: success rate, pulses, error, time.

For each condition one simulated bringup (sim_node, mocap_node, gait_node; as ``make demo``)
is started, and ``--runs`` goals are steered one after another with ``TridentCommander``,
alternating the demo's goal and obstacle (40 cm up around a 12 x 10 cm block) with a second goal
(15 cm right, 25 cm up, no obstacle). Goals are relative to the head at the start of each run,
so the robot keeps climbing from run to run as it would in a lab session. The quiet condition is
the baseline the others are compared with (time ratio).

    python bench/bench_steer_robustness.py            # all conditions, 10 runs each
    python bench/bench_steer_robustness.py --runs 3 --only quiet hogs
    python bench/bench_steer_robustness.py --quick    # quiet and mocap stall, the demo goal
    python bench/bench_steer_robustness.py --tolerance 0.015          # the centimetre goal
    python bench/bench_steer_robustness.py --only mocapstall rtf5 --hogs 2  # and loaded

Oracle (bench/benchcheck.py): every run reached its goal. Times and their ratios are
informative.
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass, field
import os
import pathlib
import queue
import random
import signal
import statistics
import subprocess
import sys
import threading
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
QUICK = ('quiet', 'mocapstall')  # the baseline, and the condition of the last regression

DEMO_GOAL = ((0.0, 0.40), [(-0.06, 0.12, 0.06, 0.22)])  # [m] relative to the head
SIDE_GOAL = ((0.15, 0.25), [])
TOLERANCE = 0.03  # [m], as the demo
RUN_TIMEOUT = 150.0  # [s] wall per goal
DEMO_RTF = 2.0  # the demo's sim speed


@dataclass(frozen=True)
class Condition:
    """One disturbance of the closed loop."""

    key: str
    label: str
    rtf: float = DEMO_RTF
    sim: dict[str, float] = field(default_factory=dict)
    hogs: int = 0
    stall: tuple[str, float, str] | None = None  # (node executable, seconds, 'jump' | 'second')


CONDITIONS = [
    Condition('quiet', 'quiet (baseline)'),
    Condition('hogs', '2 CPU hogs', hogs=2),
    Condition('lat150', 'mocap latency 150 ms', sim={'marker_latency': 0.15}),
    Condition('lat400', 'mocap latency 400 ms', sim={'marker_latency': 0.40}),
    Condition('dropouts', 'mocap dropouts 0.5 s every 3 s',
              sim={'marker_dropout_period': 3.0, 'marker_dropout_duration': 0.5}),
    Condition('rtf1', 'sim real_time_factor 1', rtf=1.0),
    Condition('rtf5', 'sim real_time_factor 5', rtf=5.0),
    Condition('gaitstall', 'gait_node stalled 300 ms once per jump',
              stall=('gait_node', 0.3, 'jump')),
    Condition('mocapstall', 'mocap_node stalled 0.7 s about once a second',
              stall=('mocap_node', 0.7, 'second')),
]


@dataclass
class Run:
    """One steered goal."""

    reached: bool
    pulses: int
    error: float  # [m]
    elapsed: float  # [s] wall, as the gait node measured it
    message: str


class Staller(threading.Thread):
    """SIGSTOP/SIGCONT a process: once per jump at a random phase, or about once a second."""

    def __init__(self, pid: int, seconds: float, every: str, jump_period: float) -> None:
        super().__init__(daemon=True)
        self.pid, self.seconds, self.every, self.jump_period = pid, seconds, every, jump_period
        self.pulses: queue.Queue[float] = queue.Queue()
        self.stop_event = threading.Event()
        self.rng = random.Random(7)
        self.stalls = 0

    def _stall(self) -> None:
        try:
            os.kill(self.pid, signal.SIGSTOP)
            self.stop_event.wait(self.seconds)
        finally:
            os.kill(self.pid, signal.SIGCONT)
        self.stalls += 1

    def run(self) -> None:
        while not self.stop_event.is_set():
            if self.every == 'second':
                self.stop_event.wait(self.rng.uniform(0.8, 1.2) - self.seconds / 2)
                self._stall()
                continue
            try:
                self.pulses.get(timeout=0.2)
            except queue.Empty:
                continue
            self.stop_event.wait(self.rng.uniform(0.0, self.jump_period))
            self._stall()


def hogs(n: int) -> list[subprocess.Popen]:
    """Start ``n`` CPU hogs (``yes > /dev/null``)."""
    return [subprocess.Popen(['yes'], stdout=subprocess.DEVNULL) for _ in range(n)]


def run_condition(cond: Condition, runs: int, log_root: pathlib.Path,
                  tolerance: float = TOLERANCE) -> tuple[list[Run], int]:
    """Bring the sim up under ``cond``, steer ``runs`` goals; return the runs and the stalls."""
    from trident_bringup.description import Backend, BringupOptions, describe
    from trident_bringup.launcher import Bringup
    from trident_bringup.motors import set_motors
    from trident_common import names
    from trident_common_ros import qos
    from trident_gait.commander import TridentCommander
    from trident_msgs.msg import GaitPulse

    specs = describe(BringupOptions(backend=Backend.SIM, real_time_factor=cond.rtf))
    changed = []
    for spec in specs:
        params = dict(spec.parameters)
        if spec.executable == 'sim_node':
            params.update(cond.sim)
        if spec.executable == 'gait_node':
            params['wall_y_max'] = 100.0  # consecutive goals climb on
        changed.append(dataclasses.replace(spec, parameters=params))
    bringup = Bringup(changed, log_dir=log_root / cond.key, report=lambda _text: None)
    hog_procs = hogs(cond.hogs)
    results: list[Run] = []
    staller = None
    commander = None
    try:
        bringup.start()
        commander = TridentCommander('bench_steer')
        if not commander.wait_until_ready(60.0) or commander.head(60.0) is None:
            raise RuntimeError(f'{cond.key}: the bringup did not come up (logs in '
                               f'{log_root / cond.key})')
        set_motors(True, timeout=30.0)
        if cond.stall is not None:
            exe, seconds, every = cond.stall
            pid = next(r.process.pid for r in bringup.running if r.spec.executable == exe)
            staller = Staller(pid, seconds, every, jump_period=1.0 / 1.3 / cond.rtf)
            commander.node.create_subscription(
                GaitPulse, names.GAIT_PULSE, lambda _m: staller.pulses.put(time.monotonic()),
                qos.COMMAND)
            staller.start()
        for i in range(runs):
            (gx, gy), obstacles = DEMO_GOAL if i % 2 == 0 else SIDE_GOAL
            hx, hy = commander.head(5.0)
            steps: dict[int, str] = {}  # measured pulse -> its planned and measured step

            def on_feedback(fb: object, steps: dict[int, str] = steps) -> None:
                if fb.pulses_measured and fb.pulses_measured not in steps:
                    steps[fb.pulses_measured] = (
                        f'pulse {fb.pulses_measured} ({fb.last_shape}): measured '
                        f'({fb.last_dx * 1000:+.1f}, {fb.last_dy * 1000:+.1f}) mm, planned '
                        f'({fb.planned_dx * 1000:+.1f}, {fb.planned_dy * 1000:+.1f}) mm, '
                        f'{fb.distance_remaining * 1000:.0f} mm left')

            ok = commander.steer_to(hx + gx, hy + gy, tolerance=tolerance,
                                    obstacles=[(a + hx, b + hy, c + hx, d + hy)
                                               for a, b, c, d in obstacles],
                                    on_feedback=on_feedback)
            res = commander.wait(RUN_TIMEOUT) if ok else None
            if res is None:
                if ok:
                    res = commander.cancel()
                results.append(Run(False, 0, float('nan'), RUN_TIMEOUT,
                                   'rejected' if not ok else 'timed out'))
            else:
                results.append(Run(res.reached, res.pulses, res.error, res.elapsed,
                                   res.message))
            r = results[-1]
            print(f'  {cond.key} run {i + 1}: {"ok  " if r.reached else "FAIL"} '
                  f'{r.pulses:3d} pulses, error {r.error * 1000:5.1f} mm, {r.elapsed:5.1f} s'
                  + ('' if r.reached else f' - {r.message}'), flush=True)
            if not r.reached:  # what the loop saw, pulse by pulse
                for n in sorted(steps):
                    print(f'      {steps[n]}', flush=True)
    finally:
        if staller is not None:
            staller.stop_event.set()
            staller.join(5.0)
        if commander is not None:
            commander.destroy()
        for h in hog_procs:
            h.kill()
        bringup.stop()
    return results, staller.stalls if staller is not None else 0


def table(rows: Sequence[tuple[Condition, list[Run], int]]) -> str:
    """Return the results as a Markdown table, with time ratios against the quiet baseline."""
    base = next((statistics.median(r.elapsed for r in runs if r.reached)
                 for c, runs, _ in rows if c.key == 'quiet' and any(r.reached for r in runs)),
                None)
    lines = ['| condition | reached | pulses (median) | final error median / max [mm] | '
             'time to goal median [s] | time vs quiet | stalls |',
             '|---|---|---|---|---|---|---|']
    for cond, runs, stalls in rows:
        ok = [r for r in runs if r.reached]
        med_t = statistics.median(r.elapsed for r in ok) if ok else float('nan')
        errors = [r.error * 1000 for r in runs if r.error == r.error] or [float('nan')]
        lines.append(
            f'| {cond.label} | {len(ok)}/{len(runs)} | '
            f'{statistics.median(r.pulses for r in runs):.0f} | '
            f'{statistics.median(errors):.1f} / {max(errors):.1f} | {med_t:.1f} | '
            + (f'{med_t / base:.2f}x' if base else '-') + f' | {stalls} |')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the conditions and print the table; exit 1 unless every run reached its goal."""
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    p.add_argument('--runs', type=int, default=10, help='goals per condition (default 10)')
    p.add_argument('--only', nargs='*', default=None, metavar='KEY',
                   help='conditions to run: ' + ', '.join(c.key for c in CONDITIONS))
    p.add_argument('--logs', type=pathlib.Path, default=ROOT / 'out' / 'bench_steer',
                   help='where the nodes log')
    p.add_argument('--tolerance', type=float, default=TOLERANCE,
                   help=f'goal tolerance [m] (default {TOLERANCE}, as the demo)')
    p.add_argument('--hogs', type=int, default=0,
                   help='CPU hogs (yes > /dev/null) added to every condition (default 0)')
    add_quick_flag(p, f'conditions {", ".join(QUICK)}, the demo goal once each')
    ns = p.parse_args(argv)
    if ns.quick:
        ns.runs, ns.only = 1, list(QUICK)
    unknown = set(ns.only or ()) - {c.key for c in CONDITIONS}
    if unknown:
        p.error(f'unknown condition(s): {", ".join(sorted(unknown))}')
    os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random().randrange(101, 200)))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    if not (0.0 < ns.tolerance < 1.0) or ns.hogs < 0:
        p.error(f'--tolerance {ns.tolerance} m must be in (0, 1) and --hogs {ns.hogs} >= 0')
    print(f'tolerance {ns.tolerance * 1000:.0f} mm, {ns.runs} runs per condition'
          + (f', {ns.hogs} CPU hogs added to each' if ns.hogs else ''), flush=True)
    rows = []
    oracle = Oracle('bench_steer_robustness')
    for cond in CONDITIONS:
        if ns.only is not None and cond.key not in ns.only:
            continue
        if ns.hogs:
            cond = dataclasses.replace(cond, hogs=cond.hogs + ns.hogs,
                                       label=f'{cond.label}, +{ns.hogs} hogs')
        print(f'== {cond.label}', flush=True)
        t0 = time.monotonic()
        runs, stalls = run_condition(cond, ns.runs, ns.logs, ns.tolerance)
        rows.append((cond, runs, stalls))
        print(f'   ({time.monotonic() - t0:.0f} s wall, load {os.getloadavg()[0]:.1f})',
              flush=True)
    print()
    print(table(rows))
    for cond, runs, _ in rows:
        oracle.at_least(f'{cond.key}: every run reached its goal',
                        sum(r.reached for r in runs), len(runs), f'of {len(runs)} runs')
    oracle.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
