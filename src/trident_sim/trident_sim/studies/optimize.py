"""``ros2 run trident_sim optimize``: single-shooting design optimisation per motor.

Maximises the drag-free apex rise of one jump over X = [L, gamma_max, omega_C, omega_E, Kp,
Kd] with Nelder-Mead inside bounds (docs/model.md#studies). The link mass is kept at its built
value when L changes (the paper does not say how mass scales); the inertia follows
I = k_isf m L^2 / 12. The search runs in coordinates scaled to the bounds so that every
component moves alike.

``--restarts N`` runs N searches per motor (the paper or grid start, then N-1 Latin-hypercube
starts drawn with ``--seed``) in parallel on the study engine's executor: local processes by
default, or a Dask cluster with ``--cluster tcp://HOST:8786`` / ``local:N``. Each restart is
one task (its Nelder-Mead iterations are sequential); the best per motor is reported, with
whether its search converged or stopped at ``--max-evals``. A progress bar counts the
evaluations (each finished search its whole budget; one search alone, each jump). Output:
``DIR/optimize.csv`` (``--out``, default ``optimize_out``), one row per search
(:data:`CSV_COLUMNS`, SI).
It is the paper's model study: gamma_max goes up to 140 deg, past the hardware range, so the
joint stops are off here (``joint_stop: none``; docs/joint_stops_and_slip.md).
"""
from __future__ import annotations

import argparse
from collections.abc import Callable
import csv
from dataclasses import dataclass, replace
import math
import pathlib
import sys

import numpy as np
from scipy.optimize import minimize

from trident_common.pulse import Pulse
from trident_sim.model import simulate_jump
from trident_sim.params import MOTOR_PRESETS, ParamError, RobotParams
from trident_sim.plant import SimulationError
from trident_sim.studies import engine
from trident_sim.studies.common import (
    DEG,
    ProgressBar,
    positive_float,
    positive_int,
    robot_params,
)

NAMES = ('L', 'gamma_max', 'omega_c', 'omega_e', 'kp', 'kd')
# The paper's optima (docs/model.md#studies): L [m], gamma_max [rad], omega_C, omega_E [rad/s],
# Kp, Kd.
PAPER = {
    '75:1': (0.182, 140 * DEG, 1580 * DEG, 900 * DEG, 1.0, 0.1),
    '50:1': (0.089, 125 * DEG, 718 * DEG, 682 * DEG, 1.6, 0.02),
    '100:1': (0.141, 132 * DEG, 1324 * DEG, 718 * DEG, 1.1, 0.05),
}


@dataclass(frozen=True)
class Design:
    """One design vector and its predicted drag-free apex rise."""

    motor: str
    x: tuple[float, ...]  # SI, in NAMES order
    apex_dy: float  # [m]
    evaluations: int = 0
    converged: bool = False  # False: stopped at max_evals (or the iteration limit)


def bounds(params: RobotParams) -> np.ndarray:
    """Return (6, 2) bounds: L 5-30 cm, gamma_max 10-140 deg, speeds up to no-load, gains."""
    w_max = params.v_ratio * params.omega_nl  # no-load speed at the supply voltage
    return np.array([[0.05, 0.30], [10 * DEG, 140 * DEG], [30 * DEG, w_max],
                     [30 * DEG, w_max], [0.05, 5.0], [0.0, 0.5]])


def apex_rise(params: RobotParams, x: np.ndarray, rtol: float) -> float:
    """Drag-free apex rise [m] of design ``x`` (0 when it does not lift off)."""
    L, gmax, wc, we, kp, kd = (float(v) for v in x)
    p = replace(params, L=L, kp=kp, kd=kd, joint_stop='none')
    try:
        r = simulate_jump(p, Pulse(gmax, wc, we), drag=False, rtol=rtol, atol=rtol * 1e-3)
    except (ParamError, SimulationError):
        return 0.0
    return r.apex_dy if r.lifted_off else 0.0


def grid_start(params: RobotParams, lo: np.ndarray, hi: np.ndarray, rtol: float) -> np.ndarray:
    """Best of a coarse gamma_max x omega_C grid around the built robot."""
    best, best_x = -1.0, None
    base = np.array([params.L, 0, 0, 900 * DEG, params.kp, params.kd])
    for g in np.linspace(lo[1], hi[1], 4):
        for w in np.linspace(lo[2], hi[2] * 0.8, 4):
            x = base.copy()
            x[1], x[2] = g, w
            x = np.clip(x, lo, hi)
            dy = apex_rise(params, x, rtol)
            if dy > best:
                best, best_x = dy, x
    return best_x


def optimize_motor(params: RobotParams, motor: str, start: str = 'paper',
                   max_evals: int = 300, rtol: float = 1e-6,
                   x0: np.ndarray | None = None,
                   progress: Callable[[int], None] | None = None) -> Design:
    """Run Nelder-Mead for one motor preset from the paper's vector, a grid or ``x0`` (SI).

    :param progress: called with the number of evaluations so far, after each one.
    :raises ValueError: for ``max_evals`` < 1.
    """
    if max_evals < 1:
        raise ValueError(f'max_evals {max_evals}: must be >= 1')
    p = params.with_motor(motor)
    b = bounds(p)
    lo, hi = b[:, 0], b[:, 1]
    if x0 is not None:
        x0 = np.clip(np.asarray(x0, float), lo, hi)
    elif start == 'paper':
        x0 = np.clip(np.array(PAPER[motor]), lo, hi)
    else:
        x0 = grid_start(p, lo, hi, rtol)
    calls = [0]

    def cost(u: np.ndarray) -> float:
        calls[0] += 1
        value = -apex_rise(p, lo + np.clip(u, 0.0, 1.0) * (hi - lo), rtol)
        if progress:
            progress(calls[0])
        return value

    u0 = (x0 - lo) / (hi - lo)
    res = minimize(cost, u0, method='Nelder-Mead', bounds=[(0.0, 1.0)] * 6,
                   options={'maxfev': max_evals, 'xatol': 1e-3, 'fatol': 1e-6,
                            'initial_simplex': _simplex(u0)})
    x = lo + np.clip(res.x, 0.0, 1.0) * (hi - lo)
    # status 0: the simplex shrank below xatol/fatol; 1 and 2: the evaluation or iteration
    # budget ran out first
    return Design(motor, tuple(float(v) for v in x), -float(res.fun), calls[0],
                  bool(res.status == 0))


def _simplex(u0: np.ndarray, size: float = 0.1) -> np.ndarray:
    """Return a simplex of edge ``size`` (bound-scaled units) stepping inwards from ``u0``."""
    pts = [u0]
    for k in range(len(u0)):
        u = u0.copy()
        u[k] = u[k] - size if u[k] + size > 1.0 else u[k] + size
        pts.append(u)
    return np.array(pts)


@dataclass(frozen=True)
class Restart:
    """One search, the unit of work sent to a worker."""

    index: int
    params: RobotParams
    motor: str
    start: str
    x0: tuple[float, ...] | None  # None: the paper/grid start
    max_evals: int
    rtol: float


def run_restart(task: Restart) -> tuple[int, Design]:
    """Run one restart (pure; executed on a worker)."""
    x0 = None if task.x0 is None else np.array(task.x0)
    return task.index, optimize_motor(task.params, task.motor, task.start, task.max_evals,
                                      task.rtol, x0)


def restarts(params: RobotParams, motors: list[str], start: str, n: int, seed: int,
             max_evals: int, rtol: float) -> list[Restart]:
    """Return ``n`` restarts per motor: the named start, then Latin-hypercube points."""
    from scipy.stats import qmc

    tasks = []
    for motor in motors:
        b = bounds(params.with_motor(motor))
        u = qmc.LatinHypercube(d=len(NAMES), seed=seed).random(max(n - 1, 0))
        starts = [None] + [tuple(float(v) for v in b[:, 0] + row * (b[:, 1] - b[:, 0]))
                           for row in u]
        tasks += [Restart(len(tasks) + k, params, motor, start, x0, max_evals, rtol)
                  for k, x0 in enumerate(starts)]
    return tasks


def optimize_parallel(tasks: list[Restart], executor: object,
                      progress: Callable[[int, int], None] | None = None) -> list[Design]:
    """Run every restart on ``executor``; return the designs in task order.

    :param progress: called as ``progress(evaluations, budget)``: a finished search counts
        its whole budget; a single search on one local process reports each evaluation.
    """
    found: dict[int, Design] = {}
    budget = sum(t.max_evals for t in tasks)
    spent = [0]
    if progress:
        progress(0, budget)
    if len(tasks) == 1 and isinstance(executor, engine.LocalExecutor):
        t = tasks[0]
        x0 = None if t.x0 is None else np.array(t.x0)
        each = (lambda n: progress(min(n, budget - 1), budget)) if progress else None
        found[t.index] = optimize_motor(t.params, t.motor, t.start, t.max_evals, t.rtol, x0,
                                        each)
        if progress:
            progress(budget, budget)
        return [found[t.index]]

    def done(result: tuple[int, Design]) -> None:
        found[result[0]] = result[1]
        spent[0] += tasks[result[0]].max_evals
        if progress:
            progress(spent[0], budget)
    executor.run(lambda i: tasks[i], list(range(len(tasks))), done, fn=run_restart)
    return [found[t.index] for t in tasks]


def best_per_motor(designs: list[Design]) -> list[Design]:
    """Return the highest-rising design of each motor (ties: the earliest restart)."""
    best: dict[str, Design] = {}
    for d in designs:
        if d.motor not in best or d.apex_dy > best[d.motor].apex_dy:
            best[d.motor] = d
    return list(best.values())


def table(designs: list[Design], reference: dict[str, float]) -> str:
    """Format the design-vector table (degrees and mm for reading)."""
    head = (f'{"motor":>6} {"L [mm]":>7} {"gmax [deg]":>10} {"wC [deg/s]":>10} '
            f'{"wE [deg/s]":>10} {"Kp":>6} {"Kd":>6} {"dy [mm]":>8} {"paper X dy":>10} '
            f'{"evals":>5} {"converged":>9}')
    lines = [head, '-' * len(head)]
    for d in designs:
        L, g, wc, we, kp, kd = d.x
        lines.append(f'{d.motor:>6} {L * 1e3:7.1f} {math.degrees(g):10.1f} '
                     f'{math.degrees(wc):10.0f} {math.degrees(we):10.0f} {kp:6.2f} {kd:6.3f} '
                     f'{d.apex_dy * 1e3:8.1f} {reference[d.motor] * 1e3:10.1f} '
                     f'{d.evaluations:5d} {"yes" if d.converged else "no":>9}')
    return '\n'.join(lines)


CSV_COLUMNS = ('motor', 'search', 'start', 'L_m', 'gamma_max_rad', 'omega_c_rad_s',
               'omega_e_rad_s', 'kp', 'kd', 'apex_dy_m', 'paper_apex_dy_m', 'evaluations',
               'converged', 'best')


def write_csv(path: pathlib.Path, tasks: list[Restart], designs: list[Design],
              reference: dict[str, float]) -> None:
    """Write one row per search (:data:`CSV_COLUMNS`, SI; floats as repr, flags 0/1)."""
    best = {id(d) for d in best_per_motor(designs)}
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(CSV_COLUMNS)
        for t, d in zip(tasks, designs, strict=True):
            start = t.start if t.x0 is None else 'latin-hypercube'
            w.writerow([d.motor, t.index, start, *(repr(v) for v in d.x), repr(d.apex_dy),
                        repr(reference[d.motor]), d.evaluations, int(d.converged),
                        int(id(d) in best)])


def main(argv: list[str] | None = None) -> int:
    """Run the optimisation from the command line; return the exit status."""
    ap = argparse.ArgumentParser(prog='optimize', description=__doc__.split('\n')[0])
    ap.add_argument('--motor', default='75:1', choices=sorted(MOTOR_PRESETS) + ['all'])
    ap.add_argument('--start', default='paper', choices=('paper', 'grid'),
                    help="start from the paper's design vector or the best of a coarse grid")
    ap.add_argument('--max-evals', type=positive_int, default=300,
                    help='jumps per search (default 300)')
    ap.add_argument('--rtol', type=float, default=1e-6, help='integration tolerance')
    ap.add_argument('--params', default=None, help='robot-file overlay (default: none)')
    ap.add_argument('--restarts', type=positive_int, default=1,
                    help='searches per motor, run in parallel (default 1: the start only)')
    ap.add_argument('--seed', type=int, default=1, help='seed of the restart points')
    ap.add_argument('--workers', type=positive_int, default=None,
                    help='local processes (default all)')
    ap.add_argument('--cluster', default=None, metavar='ADDRESS',
                    help='run the restarts on Dask: tcp://HOST:8786 or local:N')
    ap.add_argument('--worker-timeout', type=positive_float, default=engine.WORKER_TIMEOUT,
                    metavar='S', help='wait this long for the first Dask worker')
    ap.add_argument('--out', default='optimize_out',
                    help='output directory for optimize.csv (default optimize_out)')
    ap.add_argument('--overwrite', action='store_true',
                    help='replace the results in a non-empty --out')
    ap.add_argument('--quiet', action='store_true', help='no progress bar')
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    try:
        engine.clear_output(out, args.overwrite, remove=False)
        base = robot_params(argparse.Namespace(params=args.params, motor='75:1', kp=None,
                                               kd=None))
    except (ParamError, engine.StudyError) as err:
        print(f'optimize: {err}', file=sys.stderr)
        return 2
    motors = sorted(MOTOR_PRESETS) if args.motor == 'all' else [args.motor]
    reference = {m: apex_rise(base.with_motor(m), np.array(PAPER[m]), args.rtol)
                 for m in motors}
    tasks = restarts(base, motors, args.start, args.restarts, args.seed, args.max_evals,
                     args.rtol)
    try:
        with engine.running(engine.executor_for(
                args.cluster, args.workers, args.worker_timeout,
                say=lambda t: print(t, flush=True))) as executor:
            print(f'optimising {", ".join(motors)}: {len(tasks)} searches from the '
                  f'{args.start} start{" and Latin-hypercube starts" if args.restarts > 1 else ""}'
                  f' on {executor}, at most {args.max_evals} jumps each ...', flush=True)
            designs = optimize_parallel(tasks, executor,
                                        ProgressBar(args.quiet, unit='evaluations'))
    except engine.StudyError as err:
        print(f'optimize: {err}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('\noptimize: interrupted; nothing was written', file=sys.stderr)
        return 130
    if args.restarts > 1:
        print(f'best of {args.restarts} searches per motor:')
    best = best_per_motor(designs)
    print(table(best, reference))
    for d in best:
        if not d.converged:
            print(f'{d.motor}: stopped at --max-evals {args.max_evals} without converging '
                  f'(the simplex had not shrunk to 1e-3 of the bounds): raise --max-evals')
    removed = engine.clear_output(out, args.overwrite)
    if removed:
        print(f'--overwrite: removed {", ".join(removed)} from {out}')
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / 'optimize.csv', tasks, designs, reference)
    print(f'wrote {out / "optimize.csv"} ({len(designs)} searches)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
