"""Steering plans with true displacements known: three regimes vs shaped pulses vs lower bound.

The "robot" is the model itself: the single jump of trident_sim for the robot as the sim node
runs it (packaged parameters, 5 mm slip per landing), on a truth grid of its own (finer than the
shaped planner's map, and not its Monte Carlo mean). On each goal, from (0, 0) m:

- ``regimes``: today's closed loop, ``SteerSession`` over the three fixed regimes with its
  table-seeded running-mean model (the baseline);
- ``shaped``: the closed loop ``ShapedSession`` over the shipped displacement map, adapted from
  each measured jump;
- ``bound``: the lower bound, the same breadth-first search run exhaustively (no beam) over a
  finer pulse lattice (2.5 deg x 100 deg/s x every omega_e) on the true displacements, positions
  merged per 2 mm cell, no spread to guard against: the fewest pulses any plan on that lattice
  needs under the same rules (clear the obstacles, never above the goal + tolerance).

Figures per planner: pulses to goal, time to goal (the pulses at the gait's 1.3 Hz, plus the
planning time measured here) and final error. The shaped planner must be within 1.2x of the
lower bound in pulses on every goal it reaches.

    python bench/bench_steer_plan.py            # full truth grid (about 2 min the first time)
    python bench/bench_steer_plan.py --quick    # coarse truth grid, < 1 min

Oracle (bench/benchcheck.py): the shaped planner reaches every goal, in no more than 1.2x the
lower bound's pulses. Times are informative.

The truth grid is cached (``--cache``, default ``~/.cache/trident/bench_steer_plan``).
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
import hashlib
import math
import os
import pathlib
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
from trident_gait.displacement_map import AdaptiveMap, DisplacementMap, default_map_path, load_map
from trident_gait.planner import PlanError, PlannerConfig, Rect
from trident_gait.regimes import GaitSettings, active_duration, make_gait, pulse_duration
from trident_gait.shaped import Lattice, LatticeSpec, plan_shaped
from trident_gait.steering import STEER_REGIMES, Gaits, ShapedSession, SteerSession

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

DEG = math.pi / 180.0
SLIP = 0.005  # [m], sim_node's default slip per landing
RATIO = 1.2  # the shaped planner's pulses may be at most this times the lower bound
SETTINGS = GaitSettings()
DEMO_BLOCK = Rect(-0.06, 0.12, 0.06, 0.22)  # trident_bringup demo's obstacle


@dataclass(frozen=True)
class Goal:
    """One scenario."""

    name: str
    goal: tuple[float, float]
    obstacles: tuple[Rect, ...] = ()
    tolerance: float = 0.01


@dataclass(frozen=True)
class Outcome:
    """One planner on one goal."""

    pulses: int
    seconds: float  # pulse time + planning time
    error: float  # [m]
    reached: bool
    note: str = ''


def truth_grid(quick: bool, cache: pathlib.Path) -> DisplacementMap:
    """Return the model's single-jump displacements on the truth grid (computed once, cached)."""
    gammas = np.arange(25.0, 90.01, 5.0 if quick else 2.5) * DEG
    omegas = np.arange(250.0, 2450.01, 200.0 if quick else 100.0) * DEG
    omega_es = np.array([600.0, 900.0, 1200.0]) * DEG
    key = hashlib.sha1(np.concatenate([gammas, omegas, omega_es, [SLIP]]).tobytes()).hexdigest()
    path = cache / f'truth-{key[:12]}.npz'
    if path.exists():
        data = np.load(path)
        return DisplacementMap(gammas, omegas, omega_es, data['dx'], data['dy'],
                               np.zeros_like(data['dx']), np.zeros_like(data['dy']))
    from trident_sim.params import RobotParams
    from trident_sim.studies.sweep import grid, sweep_batch

    params = replace(RobotParams(), slip=SLIP)
    g, w = grid(gammas, omegas)
    dx = np.empty((gammas.size, omegas.size, omega_es.size))
    dy = np.empty_like(dx)
    started = time.perf_counter()
    for k, e in enumerate(omega_es):
        cols = sweep_batch(params, g, w, float(e))
        dx[..., k] = cols['apex_dx_m'].reshape(gammas.size, omegas.size)
        dy[..., k] = cols['net_dy_m'].reshape(gammas.size, omegas.size)
    print(f'truth grid: {dx.size} model jumps in {time.perf_counter() - started:.1f} s '
          f'(cached in {path})', flush=True)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, dx=dx, dy=dy)
    return DisplacementMap(gammas, omegas, omega_es, dx, dy, np.zeros_like(dx),
                           np.zeros_like(dy))


def true_step(truth: DisplacementMap, gamma_max: float, omega_c: float,
              omega_e: float) -> Displacement:
    """Return the model's jump for a pulse."""
    dx, dy = truth.predict_arrays(gamma_max, omega_c, omega_e)[0][:2]
    return Displacement(float(dx), float(dy))


def run_regimes(scenario: Goal, truth: DisplacementMap, budget: int) -> Outcome:
    """Today's closed loop over the three regimes."""
    specs = {r: make_gait(r, SETTINGS) for r in STEER_REGIMES}
    model = DisplacementModel(load_table(default_table_path()), specs)
    config = PlannerConfig(tolerance=scenario.tolerance, max_pulses=budget)
    pos, seconds = (0.0, 0.0), 0.0
    try:
        session = SteerSession(scenario.goal, pos, Gaits(specs), model, scenario.obstacles,
                               config, budget)
    except PlanError as err:
        return Outcome(0, 0.0, math.dist(pos, scenario.goal), False, str(err)[:60])
    previous = None
    for i in range(budget + 1):
        t0 = time.perf_counter()
        decision = session.decide(pos, i)
        seconds += time.perf_counter() - t0
        if decision.finished:
            return Outcome(session.pulses_sent, seconds, math.dist(pos, scenario.goal),
                           decision.reached, '' if decision.reached else decision.message[:60])
        p = decision.pulse
        step = true_step(truth, p.gamma_max, p.omega_c, p.omega_e)
        model.update(pulse_key(decision.regime, p, decision.regime is previous), step)
        previous = decision.regime
        seconds += pulse_duration(p)
        pos = (pos[0] + step.dx, pos[1] + step.dy)
    return Outcome(session.pulses_sent, seconds, math.dist(pos, scenario.goal), False, 'loop')


def run_shaped(scenario: Goal, truth: DisplacementMap, base: DisplacementMap,
               budget: int) -> Outcome:
    """The shaped closed loop, adapting the shipped map."""
    model = AdaptiveMap(base)
    config = PlannerConfig(tolerance=scenario.tolerance, max_pulses=budget)
    pos, seconds = (0.0, 0.0), 0.0
    t0 = time.perf_counter()
    try:
        session = ShapedSession(scenario.goal, pos, model, scenario.obstacles, config, budget,
                                SETTINGS)
    except PlanError as err:
        return Outcome(0, time.perf_counter() - t0, math.dist(pos, scenario.goal), False,
                       str(err)[:60])
    seconds += time.perf_counter() - t0
    for i in range(budget + 1):
        t0 = time.perf_counter()
        decision = session.decide(pos, i)
        seconds += time.perf_counter() - t0
        if decision.finished:
            return Outcome(session.pulses_sent, seconds, math.dist(pos, scenario.goal),
                           decision.reached, '' if decision.reached else decision.message[:60])
        p = decision.pulse
        step = true_step(truth, p.gamma_max, p.omega_c, p.omega_e)
        session.observe(p, step)
        seconds += pulse_duration(p)
        pos = (pos[0] + step.dx, pos[1] + step.dy)
    return Outcome(session.pulses_sent, seconds, math.dist(pos, scenario.goal), False, 'loop')


def run_bound(scenario: Goal, truth: DisplacementMap, quick: bool, budget: int) -> Outcome:
    """The exhaustive search over a fine lattice on the true displacements."""
    spec = LatticeSpec(gamma_step=(5.0 if quick else 2.5) * DEG,
                       omega_step=(200.0 if quick else 100.0) * DEG,
                       merge=0.003 if quick else 0.001, beam=10 ** 9,
                       cell=0.004 if quick else 0.002)
    lattice = Lattice(truth, spec, gamma_limit=SETTINGS.limits.gamma_max,
                      omega_limit=SETTINGS.limits.omega_max)
    config = PlannerConfig(tolerance=scenario.tolerance, max_pulses=budget)
    t0 = time.perf_counter()
    try:
        plan = plan_shaped((0.0, 0.0), scenario.goal, truth, lattice, scenario.obstacles,
                           config)
    except PlanError as err:
        return Outcome(0, time.perf_counter() - t0, math.dist((0.0, 0.0), scenario.goal),
                       False, str(err)[:60])
    pulse_time = 0.0
    for s in plan.steps:
        active = active_duration(s.shape.gamma_max, s.shape.omega_c, s.shape.omega_e)
        pulse_time += active + max(SETTINGS.rest_time, 1.0 / SETTINGS.pulse_rate - active)
    # the bound's time is its pulses only: its search is an offline oracle
    return Outcome(plan.pulses, pulse_time, plan.error, True,
                   f'search {time.perf_counter() - t0:.1f} s')


def scenarios(truth: DisplacementMap) -> list[Goal]:
    """The demo's goal and the others of the issue, at 10 mm unless named."""
    # a lattice point: three pulses of the shaped lattice (80 deg, +850 deg/s, 900 deg/s)
    one = truth.predict_arrays(80.0 * DEG, 850.0 * DEG, 900.0 * DEG)[0]
    lattice_point = (round(3 * float(one[0]), 4), round(3 * float(one[1]), 4))
    gap = (Rect(-0.40, 0.15, -0.05, 0.25), Rect(0.05, 0.15, 0.40, 0.25))
    return [
        Goal('demo 0.05', (0.0, 0.40), (DEMO_BLOCK,), 0.05),
        Goal('demo 0.01', (0.0, 0.40), (DEMO_BLOCK,)),
        Goal('straight up', (0.0, 0.60)),
        Goal('far sideways', (0.40, 0.15)),
        Goal('narrow gap', (0.0, 0.45), gap),
        Goal('lattice +5 mm', (lattice_point[0] + 0.005, lattice_point[1])),
        Goal('lattice +15 mm', (lattice_point[0] + 0.015, lattice_point[1])),
    ]


def cell(o: Outcome) -> str:
    mark = '' if o.reached else ' NOT'
    return f'{o.pulses:3d} {o.seconds:6.1f} s {o.error * 1000:5.1f} mm{mark}'


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; exit 1 when the shaped planner misses 1.2x of the bound."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    add_quick_flag(parser, 'coarse truth grid and bound')
    parser.add_argument('--budget', type=int, default=60, help='pulse budget per goal')
    parser.add_argument('--cache', type=pathlib.Path,
                        default=pathlib.Path(os.environ.get('XDG_CACHE_HOME',
                                                            pathlib.Path.home() / '.cache'))
                        / 'trident' / 'bench_steer_plan')
    args = parser.parse_args(argv)
    oracle = Oracle('bench_steer_plan')  # the machine line first
    started = time.perf_counter()
    truth = truth_grid(args.quick, args.cache)
    base = load_map(default_map_path())
    print(f'{"goal":<15} {"tol":>5} | {"three regimes":^24} | {"shaped":^24} | '
          f'{"lower bound":^24} | ratio')
    print(f'{"":<15} {"[m]":>5} | {"pulses time error":^24} | {"pulses time error":^24} | '
          f'{"pulses time error":^24} |')
    checks = []
    for sc in scenarios(truth):
        regimes = run_regimes(sc, truth, args.budget)
        shaped = run_shaped(sc, truth, base, args.budget)
        # the shaped loop's count bounds the search (it prunes by it); none found: the budget
        bound = run_bound(sc, truth, args.quick, shaped.pulses if shaped.reached else args.budget)
        if not bound.reached and shaped.reached:
            bound = run_bound(sc, truth, args.quick, args.budget)
        ratio = shaped.pulses / bound.pulses if bound.reached and bound.pulses else math.nan
        print(f'{sc.name:<15} {sc.tolerance:5.3f} | {cell(regimes):>24} | {cell(shaped):>24} | '
              f'{cell(bound):>24} | {ratio:5.2f}', flush=True)
        for name, o in (('three regimes', regimes), ('shaped', shaped), ('bound', bound)):
            if o.note:
                print(f'    {name}: {o.note}')
        checks.append((sc.name, shaped, bound))
    print(f'({time.perf_counter() - started:.0f} s; time = pulses at {SETTINGS.pulse_rate} Hz '
          "+ planning; the bound's time is its pulses only)")
    for name, shaped, bound in checks:
        oracle.check(f'{name}: the shaped planner reaches the goal', shaped.reached, shaped.note)
        if shaped.reached and bound.reached:
            oracle.within(f'{name}: shaped pulses within {RATIO}x of the lower bound',
                          shaped.pulses, RATIO * bound.pulses, 'pulses')
    oracle.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
