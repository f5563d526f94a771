"""``ros2 run trident_sim uncertainty``: Monte Carlo over uncertain robot parameters.

Each sample is one robot drawn from the parameter distribution; it jumps every design point
(gamma_max x omega_C, by default the gait's displacement-table grid) in one batched call on the
study engine (local processes, or Dask with ``--cluster``; ``--resume DIR`` finishes a stopped
study). The distribution is either a calibration's estimate and covariance (multivariate
normal, ``--calibration FILE``) or intervals given by hand (uniform, ``--interval
NAME=LO:HI``, CLI units), or both (independent). Samples that are not physical (a negative drag,
say) are drawn again; the seed makes the draw, and so the study, repeatable.

Calibration YAML (SI units)::

    calibration:
      parameters: [c_x, c_y]          # RobotParams fields
      estimate: [0.08, 0.45]          # or a mapping {c_x: 0.08, c_y: 0.45}
      covariance: [[1.0e-4, 0.0], [0.0, 4.0e-3]]

Per design point it reports the mean, standard deviation and 5-95 % range of the apex rise
``dy``, the lateral displacement ``dx``, the net rise (after slip) and the efficiency, and the
probability that the pulse still rises more than its slip (``net_dy > 0``). Output:
``uncertainty.csv`` (one row per design point, :data:`SUMMARY_COLUMNS`), ``results/`` (every
sample's jumps, Parquet). ``trident_gait``'s ``make_table --spread uncertainty.csv`` turns the
spread into the displacement table's ``dx_std``/``dy_std``.
"""
from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
import csv
from dataclasses import dataclass, fields, replace
import math
import pathlib
import sys

import numpy as np
import yaml

from trident_sim.params import ParamError, RobotParams
from trident_sim.studies import engine, sweep
from trident_sim.studies.common import (
    add_engine_flags,
    add_robot_flags,
    robots_for,
    run_cli,
    study_for,
)
from trident_sim.studies.engine import Study, StudyError
from trident_sim.studies.space import (
    DEG,
    MOTOR,
    PARAMETERS,
    SpecError,
    parse_assignment,
    parse_vary,
    range_axis,
)

# The displacement table's grid (trident_gait config), where the gait's regimes lie [deg].
TABLE_GAMMA = (30.0, 90.0, 20.0)
TABLE_OMEGA = (500.0, 2500.0, 500.0)  # [deg/s]
STATS = ('mean', 'std', 'p05', 'p95')
QUANTITIES = {'dy': 'apex_dy_m', 'dx': 'apex_dx_m', 'net_dy': 'net_dy_m',
              'efficiency': 'efficiency'}
SUMMARY_COLUMNS = ('gamma_max_rad', 'omega_c_rad_s', 'omega_e_rad_s', 'samples',
                   *(f'{q}_{s}{"_m" if q != "efficiency" else ""}'
                     for q in QUANTITIES for s in STATS), 'p_rise_above_slip')
MAX_DRAWS = 100  # draws per requested sample before the distribution is called non-physical


@dataclass(frozen=True)
class Distribution:
    """Uncertain robot parameters: a multivariate normal and/or independent uniforms (SI)."""

    normal_names: tuple[str, ...] = ()
    mean: tuple[float, ...] = ()
    covariance: tuple[tuple[float, ...], ...] = ()
    intervals: tuple[tuple[str, float, float], ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """Every uncertain parameter."""
        return self.normal_names + tuple(n for n, _, _ in self.intervals)

    def sample(self, base: RobotParams, n: int, seed: int) -> list[dict[str, float]]:
        """Draw ``n`` physical samples (RobotParams overrides), repeatably.

        :raises ParamError: if valid samples are too rare (the distribution is non-physical).
        """
        rng = np.random.default_rng(seed)
        out: list[dict[str, float]] = []
        for _ in range(MAX_DRAWS * n):
            if len(out) == n:
                return out
            draw: dict[str, float] = {}
            if self.normal_names:
                x = rng.multivariate_normal(self.mean, self.covariance, method='cholesky')
                draw.update(zip(self.normal_names, (float(v) for v in x), strict=True))
            for name, lo, hi in self.intervals:
                draw[name] = float(rng.uniform(lo, hi))
            try:
                replace(base, **draw)
            except ParamError:
                continue
            out.append(draw)
        if len(out) < n:
            raise ParamError(f'only {len(out)} of {MAX_DRAWS * n} draws of '
                             f'{", ".join(self.names)} were physical')
        return out


def load_calibration(path: pathlib.Path) -> Distribution:
    """Read a calibration YAML (see the module docstring).

    :raises ParamError: missing file, unknown parameter, or a covariance that is not a
        symmetric positive semi-definite matrix of the right size.
    """
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as err:
        raise ParamError(f'cannot read calibration {path}: {err.strerror}') from None
    except yaml.YAMLError as err:
        raise ParamError(f'calibration {path} is not valid YAML: {err}') from None
    cal = data.get('calibration') if isinstance(data, dict) else None
    if not isinstance(cal, dict):
        raise ParamError(f'calibration {path} has no "calibration:" mapping')
    try:
        names = tuple(cal['parameters'])
        est = cal['estimate']
        mean = [float(est[n]) for n in names] if isinstance(est, dict) else \
            [float(v) for v in est]
        cov = np.array(cal['covariance'], dtype=float)
    except (KeyError, TypeError, ValueError) as err:
        raise ParamError(f'calibration {path}: missing or non-numeric field ({err})') from None
    known = {f.name for f in fields(RobotParams)}
    for n in names:
        if n not in known:
            raise ParamError(f'calibration {path}: unknown parameter {n!r}')
    k = len(names)
    if len(mean) != k or cov.shape != (k, k):
        raise ParamError(f'calibration {path}: {k} parameters need {k} estimates and a '
                         f'{k}x{k} covariance (got {len(mean)}, {cov.shape})')
    if not np.allclose(cov, cov.T) or np.linalg.eigvalsh(cov).min() < -1e-12 * abs(cov).max():
        raise ParamError(f'calibration {path}: covariance must be symmetric positive '
                         f'semi-definite')
    return Distribution(names, tuple(mean), tuple(map(tuple, cov.tolist())))


def parse_interval(spec: str) -> tuple[str, float, float]:
    """Parse ``NAME=LO:HI`` (CLI units) into (name, lo, hi) in SI."""
    name, text = parse_assignment(spec, '--interval')
    if name == MOTOR or name in ('gamma_max', 'omega_c', 'omega_e', 'rest'):
        raise SpecError(f'--interval {spec}: only robot parameters can be uncertain')
    try:
        lo, hi = (float(v) for v in text.split(':'))
    except ValueError:
        raise SpecError(f'--interval {spec}: expected NAME=LO:HI') from None
    if not lo < hi:
        raise SpecError(f'--interval {spec}: empty interval, need LO < HI')
    par = PARAMETERS[name]
    try:
        return name, par.to_si(lo), par.to_si(hi)
    except SpecError as err:
        raise SpecError(f'--interval {spec}: {err}') from None


def make_study(robots: Mapping[str, Mapping[str, float]], motor: str,
               dist: Distribution, n_samples: int, seed: int,
               design: Sequence[engine.Axis], **kwargs: object) -> Study:
    """Return the Monte Carlo study: ``n_samples`` robots x the design grid."""
    if n_samples < 2:
        raise SpecError(f'--samples {n_samples}: need at least 2')
    if not dist.names:
        raise SpecError('no uncertain parameter: give --calibration FILE or --interval')
    for a in design:
        if not a.is_pulse:
            raise SpecError(f'--vary {a.name}: the design grid varies pulse fields only '
                            f'(gamma_max, omega_c, omega_e, rest)')
    samples = dist.sample(RobotParams(**robots[motor]), n_samples, seed)
    return sweep.make_study(robots, motor, design, kind='uncertainty', samples=samples,
                            **kwargs)


def summarize_samples(study: Study, cols: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Return :data:`SUMMARY_COLUMNS`, one value per design point (NaN-aware)."""
    n_s, n_p = len(study.samples), study.n_pulses
    out: dict[str, np.ndarray] = {}
    for c in ('gamma_max_rad', 'omega_c_rad_s', 'omega_e_rad_s'):
        out[c] = cols[c][:n_p]
    out['samples'] = np.full(n_p, n_s)
    for q, c in QUANTITIES.items():
        x = cols[c].reshape(n_s, n_p)  # point order: sample-major
        unit = '' if q == 'efficiency' else '_m'
        out[f'{q}_mean{unit}'] = np.nanmean(x, axis=0)
        out[f'{q}_std{unit}'] = np.nanstd(x, axis=0, ddof=1)
        out[f'{q}_p05{unit}'] = np.nanpercentile(x, 5, axis=0)
        out[f'{q}_p95{unit}'] = np.nanpercentile(x, 95, axis=0)
    out['p_rise_above_slip'] = np.mean(cols['net_dy_m'].reshape(n_s, n_p) > 0.0, axis=0)
    return out


def write_summary(path: pathlib.Path, summary: Mapping[str, np.ndarray]) -> None:
    """Write the per-design-point summary CSV (floats as repr)."""
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(SUMMARY_COLUMNS)
        for row in zip(*(summary[c] for c in SUMMARY_COLUMNS), strict=True):
            w.writerow([repr(float(v)) for v in row])


def read_summary(path: pathlib.Path) -> dict[str, np.ndarray]:
    """Read an ``uncertainty.csv`` back into float columns."""
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    return {c: np.array([float(r[c]) for r in rows]) for c in SUMMARY_COLUMNS}


def report_text(summary: Mapping[str, np.ndarray]) -> str:
    """Return the per-design-point table for the console (degrees, mm)."""
    head = (f'{"gmax":>5} {"wC":>6} | {"dy mean [5-95%] mm":>22} | '
            f'{"dx mean [5-95%] mm":>24} | {"eff mean [5-95%]":>20} | {"P(rise>slip)":>12}')
    lines = [head, '-' * len(head)]

    def rng(k: int, q: str, scale: float, fmt: str) -> str:
        unit = '' if q == 'efficiency' else '_m'
        m, lo, hi = (summary[f'{q}_{s}{unit}'][k] * scale for s in ('mean', 'p05', 'p95'))
        return f'{m:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]'
    for k in range(len(summary['gamma_max_rad'])):
        lines.append(f'{math.degrees(summary["gamma_max_rad"][k]):5.0f} '
                     f'{math.degrees(summary["omega_c_rad_s"][k]):6.0f} | '
                     f'{rng(k, "dy", 1e3, "6.1f"):>22} | {rng(k, "dx", 1e3, "6.1f"):>24} | '
                     f'{rng(k, "efficiency", 1.0, "5.3f"):>20} | '
                     f'{summary["p_rise_above_slip"][k]:12.2f}')
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser (degrees on the command line)."""
    p = argparse.ArgumentParser(prog='uncertainty', description=__doc__.split('\n')[0])
    p.add_argument('--calibration', type=pathlib.Path, default=None,
                   help='YAML with estimate and covariance of robot parameters (SI)')
    p.add_argument('--interval', action='append', default=[], metavar='NAME=LO:HI',
                   help='uniform interval of a robot parameter (CLI units; repeatable)')
    p.add_argument('--samples', type=int, default=200, help='Monte Carlo samples (default 200)')
    p.add_argument('--seed', type=int, default=1, help='random seed (default 1)')
    p.add_argument('--vary', action='append', default=[], metavar='NAME=START:STOP:STEP',
                   help='design axis (pulse fields; default the displacement-table grid '
                        'gamma_max=30:90:20, omega_c=500:2500:500)')
    p.add_argument('--omega-e', type=float, default=900.0, help='[deg/s] (default 900)')
    add_robot_flags(p)
    add_engine_flags(p, sweep.CHUNK_SIZE)
    p.add_argument('--out', default='uncertainty_out', help='output directory')
    return p


def study_from_args(args: argparse.Namespace) -> Study:
    """Build the Monte Carlo study the flags describe."""
    dist = load_calibration(args.calibration) if args.calibration else Distribution()
    intervals = tuple(parse_interval(s) for s in args.interval)
    clash = set(dist.normal_names) & {n for n, _, _ in intervals}
    if clash:
        raise SpecError(f'--interval {sorted(clash)[0]}: also in the calibration')
    dist = replace(dist, intervals=intervals)
    design = [parse_vary(s) for s in args.vary]
    names = {a.name for a in design}
    if 'gamma_max' not in names:
        design.append(range_axis('gamma_max', *TABLE_GAMMA, 'default gamma_max'))
    if 'omega_c' not in names:
        design.append(range_axis('omega_c', *TABLE_OMEGA, 'default omega_c'))
    if not (math.isfinite(args.omega_e) and args.omega_e > 0):
        raise ParamError(f'--omega-e {args.omega_e}: must be > 0 deg/s')
    robots = robots_for(args, (args.motor,))
    return make_study(robots, args.motor, dist, args.samples, args.seed, design,
                      omega_e=args.omega_e * DEG, drag=not args.no_drag, rtol=args.rtol,
                      atol=args.atol, chunk_size=args.chunk_size or sweep.CHUNK_SIZE)


def main(argv: list[str] | None = None) -> int:
    """Run the Monte Carlo study from the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        out, study = study_for(args, 'uncertainty', study_from_args, parser)
    except (ParamError, SpecError, StudyError, ValueError) as err:
        print(f'uncertainty: {err}', file=sys.stderr)
        return 2
    report = run_cli(args, 'uncertainty', study, out, describe)
    if isinstance(report, int):
        return report
    study, table = engine.load_results(out)
    summary = summarize_samples(study, engine.columns(table))
    write_summary(out / 'uncertainty.csv', summary)
    print(report_text(summary))
    print(f'computed {report.computed} chunks ({report.skipped} already done) in '
          f'{report.wall_s:.1f} s; wrote {out / "uncertainty.csv"} and {out / engine.RESULTS}')
    return 0


def describe(study: Study) -> str:
    """One line for the console: samples, design points, chunks."""
    names = ', '.join(study.samples[0])
    return (f'uncertainty: {len(study.samples)} samples of {names} x {study.n_pulses} design '
            f'points = {study.n_points} jumps in {study.n_chunks} chunks')


if __name__ == '__main__':
    sys.exit(main())
