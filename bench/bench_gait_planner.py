"""Planning time per replan of trident_gait's segment planner vs a naive exhaustive planner.

Each scenario runs a closed-loop steering session on a model robot (table displacement with 20 %
bias and noise), timing every replan. The baseline, measured in the same run, enumerates every
lateral-vertical-lateral pulse-count triple (both lateral directions, up to 40 pulses each) with
the same collision checks. Target: median and p99 per replan < 10 ms (timing: informative).

Oracle (benchcheck.py): every session reaches its goal, and in every scenario the first plan
costs no more than the naive planner's best by the planner's own cost (pulses, plus
``EXCESS_WEIGHT`` per tolerance of predicted error beyond the tolerance); the speed-up fails
only below 1x. ``--quick``: the 0- and 5-obstacle scenarios.
"""
from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import sys
import time

import numpy as np

from trident_gait.displacement import (
    Displacement,
    DisplacementModel,
    default_table_path,
    load_table,
    pulse_key,
)
from trident_gait.planner import EXCESS_WEIGHT, PlannerConfig, Rect, Steps, plan_path
from trident_gait.regimes import make_gait
from trident_gait.steering import STEER_REGIMES, Gaits, SteerSession

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

CONFIG = PlannerConfig(tolerance=0.03, max_pulses=300)
TABLE = load_table(default_table_path())
SPECS = {r: make_gait(r) for r in STEER_REGIMES}


def obstacles(n: int, seed: int = 3) -> list[Rect]:
    """One obstacle on the straight path plus ``n - 1`` random ones away from start and goal."""
    if n == 0:
        return []
    rng = np.random.default_rng(seed)
    rects = [Rect(-0.05, 0.1, 0.12, 0.2)]
    while len(rects) < n:
        x, y = rng.uniform(-0.9, 0.9), rng.uniform(0.4, 2.5)
        rects.append(Rect(x, y, x + 0.05, y + 0.05))
    return rects


def naive_plan(start, goal, steps: Steps, obs, config=CONFIG, limit=40):
    """Enumerate all (lateral n1, vertical nv, lateral n3) triples; return the best pulse count."""
    best = None
    v_dy = steps.vertical_rise
    for d1 in (steps.left, steps.right):
        for n1 in range(limit + 1):
            r1 = d1.run(n1)
            p1 = (start[0] + r1.dx, start[1] + r1.dy)
            for d3 in (steps.left, steps.right):
                for n3 in range(limit + 1):
                    r3 = d3.run(n3)
                    rise = goal[1] - p1[1] - r3.dy
                    nv = max(0, round(rise / v_dy))
                    v = steps.vertical_run(nv)
                    p2 = (p1[0] + v.dx, p1[1] + v.dy)
                    p3 = (p2[0] + r3.dx, p2[1] + r3.dy)
                    err = math.dist(p3, goal)
                    cost = (max(err - config.tolerance, 0.0), n1 + nv + n3)
                    if best is not None and cost >= best[0]:
                        continue
                    segs = ((start, p1, 0.0), (p1, p2, steps.sway), (p2, p3, 0.0))
                    if any(o.inflated(config.obstacle_margin + s).hits_segment(a, b)
                           for a, b, s in segs for o in obs):
                        continue
                    best = (cost, (n1, nv, n3))
    return best


def closed_loop(goal, obs, planner):
    """Run one steering session; return the replan times [s] and whether the goal was reached."""
    model = DisplacementModel(TABLE, SPECS)
    gaits = Gaits(SPECS)
    session = SteerSession(goal, (0.0, 0.0), gaits, model, obs, CONFIG)
    rng = np.random.default_rng(0)
    pos, times = (0.0, 0.0), []
    for i in range(CONFIG.max_pulses):
        if planner == 'naive':
            steps = gaits.steps(model)
            t0 = time.perf_counter()
            naive_plan(pos, goal, steps, obs)
            times.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        decision = session.decide(pos, i)
        if planner == 'segment':
            times.append(time.perf_counter() - t0)
        if decision.finished:
            return times, decision.reached
        d = TABLE.lookup(decision.pulse.gamma_max, decision.pulse.omega_c)
        step = Displacement(0.8 * d.dx + rng.normal(0, 5e-4), 0.8 * d.dy + rng.normal(0, 5e-4))
        model.update(pulse_key(decision.regime, decision.pulse), step)
        pos = (pos[0] + step.dx, pos[1] + step.dy)
    return times, False


def plan_cost_excess(error: float) -> float:
    """The planner's cost [pulses] of a predicted error beyond the tolerance."""
    return EXCESS_WEIGHT * max(error - CONFIG.tolerance, 0.0) / CONFIG.tolerance


def figures(times):
    ms = sorted(t * 1e3 for t in times)
    return statistics.median(ms), ms[min(len(ms) - 1, int(0.99 * len(ms)))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_quick_flag(ap, 'the 0- and 5-obstacle scenarios, 20 warm first plans')
    args = ap.parse_args()
    oracle = Oracle('bench_gait_planner')
    goal = (0.1, 0.3)
    print(f'{"obstacles":>9} {"replans":>7} {"segment med/p99 [ms]":>22} '
          f'{"naive med/p99 [ms]":>20} {"speed-up":>8} reached')
    worst = 0.0
    speedups = []
    steps0 = Gaits(SPECS).steps(DisplacementModel(TABLE, SPECS))
    for n in (0, 5) if args.quick else (0, 1, 5, 20):
        obs = obstacles(n)
        first, best = plan_path((0.0, 0.0), goal, steps0, obs, CONFIG), naive_plan(
            (0.0, 0.0), goal, steps0, obs)
        ours = first.pulses + plan_cost_excess(first.error)
        theirs = math.inf if best is None else sum(best[1]) + plan_cost_excess(
            best[0][0] + CONFIG.tolerance)
        oracle.check(f'{n} obstacles: first plan costs no more than the naive best',
                     ours <= theirs + 1e-9,
                     f'{first.pulses} pulses, error {first.error * 1e3:.1f} mm, cost {ours:.2f}; '
                     + (f'naive {sum(best[1])} pulses, cost {theirs:.2f}' if best else
                        'naive found none'))
        seg, reached = closed_loop(goal, obs, 'segment')
        oracle.check(f'{n} obstacles: the session reached the goal', reached)
        naive, _ = closed_loop(goal, obs, 'naive')
        s_med, s_p99 = figures(seg)
        worst = max(worst, s_p99)
        n_med, n_p99 = figures(naive)
        speedups.append(n_med / s_med)
        ratio = f'{n_med / s_med:7.0f}x'
        naive_txt = f'{n_med:9.3f} / {n_p99:8.3f}'
        print(f'{n:9d} {len(seg):7d} {s_med:11.3f} / {s_p99:8.3f} {naive_txt:>20} {ratio:>8} '
              f'{reached}')
    # warm single plan for reference: the first plan of the one-obstacle scenario
    steps = Gaits(SPECS).steps(DisplacementModel(TABLE, SPECS))
    warm = 20 if args.quick else 200
    t0 = time.perf_counter()
    for _ in range(warm):
        plan_path((0.0, 0.0), goal, steps, obstacles(1), CONFIG)
    first = (time.perf_counter() - t0) / warm * 1e3
    print(f'first plan, 1 obstacle: {first:.3f} ms')
    print(f'target < 10 ms per replan: worst p99 {worst:.3f} ms -> '
          f'{"OK" if worst < 10.0 else "MISSED"} (timing: informative)')
    oracle.ratio('median replan speed-up over naive (smallest scenario)', min(speedups))
    oracle.finish()


if __name__ == '__main__':
    main()
