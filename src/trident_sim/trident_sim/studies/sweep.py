"""``ros2 run trident_sim sweep``: parameter-variation studies over any model parameters.

Without ``--vary`` this is the paper's study: gamma_max 15..90 deg x omega_C 70..3850 deg/s,
880 jumps from hanging rest to the apex (drag on). ``--vary NAME=START:STOP:STEP`` (repeatable,
CLI units: degrees, deg/s, m, kg, N, ...) adds or replaces an axis; ``--vary motor=50:1,75:1``
lists motor presets. The study runs on the engine of :mod:`trident_sim.studies.engine`: chunks
of points on local processes, or on a Dask cluster with ``--cluster``; ``--resume DIR``
finishes a study that was stopped.

Output (``--out``): ``results/`` (Parquet, one file per chunk, the study's description in
``results/_common_metadata``), ``sweep.csv`` for small studies, and contour PNGs for two varied
axes (``--plot X,Y``; every other axis fixed by ``--plot-at NAME=VALUE`` or reduced by max).

CSV columns (one row per point, SI units): :data:`COLUMNS`, then one column per varied robot
parameter (e.g. ``L_m``, ``motor``). ``lifted_off`` is 0/1, times are NaN without lift-off,
``apex_dy_m, apex_dx_m`` are the head displacement at the apex (wall +y up / +x right; 0
without lift-off), ``net_dy_m`` is after slip, ``vertical_to_lateral`` = apex_dy / |apex_dx|,
``efficiency`` = 3 m g apex_dy / work_signed, ``specific_resistance`` = 1/efficiency.
"""
from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
import csv
from dataclasses import replace
import math
import pathlib
import sys
import time

import numpy as np

from trident_sim.integrator import PulseArrays
from trident_sim.params import ParamError, RobotParams
from trident_sim.studies import engine
from trident_sim.studies.common import (
    add_engine_flags,
    add_robot_flags,
    robots_for,
    run_cli,
    study_for,
)
from trident_sim.studies.engine import Study, StudyError, robot_fields
from trident_sim.studies.space import (
    DEG,
    MOTOR,
    PARAMETERS,
    Axis,
    SpecError,
    canonical,
    parse_fixed,
    parse_vary,
    range_axis,
)

COLUMNS = ('gamma_max_rad', 'omega_c_rad_s', 'omega_e_rad_s', 'lifted_off', 'liftoff_time_s',
           'apex_time_s', 'apex_dy_m', 'apex_dx_m', 'net_dy_m', 'vertical_to_lateral',
           'work_signed_j', 'work_positive_j', 'efficiency', 'specific_resistance', 'kp', 'kd',
           'drag')
CSV_MAX_POINTS = 20000  # above this only Parquet is written (unless --csv)
CHUNK_SIZE = 256  # points per chunk: large enough for numpy, small enough to balance
PAPER_GAMMA = (15.0, 90.0, 5.0)  # [deg] start, stop, step
PAPER_OMEGA = (70.0, 3850.0, 70.0)  # [deg/s]


def sweep_batch(params: RobotParams, gamma_max: np.ndarray, omega_c: np.ndarray,
                omega_e: float, *, drag: bool = True, rtol: float = 1e-6,
                atol: float = 1e-9) -> dict[str, np.ndarray]:
    """Simulate every (gamma_max, omega_c) point in one batch; return the result columns."""
    n = len(gamma_max)
    pulses = PulseArrays(np.asarray(gamma_max, float), np.asarray(omega_c, float),
                         np.full(n, float(omega_e)), np.zeros(n))
    res = engine.run_chunk(engine.Chunk(0, params, pulses, np.arange(n), drag, rtol, atol))
    return res.columns


def grid(gammas: Sequence[float], omegas: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Return flattened (gamma_max, omega_c) [rad, rad/s], gamma-major (the study's order)."""
    g, w = np.meshgrid(np.asarray(gammas, float), np.asarray(omegas, float), indexing='ij')
    return g.ravel(), w.ravel()


def run_grid(params: RobotParams, gammas: Sequence[float], omegas: Sequence[float],
             omega_e: float, *, drag: bool = True, rtol: float = 1e-6, atol: float = 1e-9,
             workers: int | None = None, cluster: str | None = None,
             chunk_size: int = CHUNK_SIZE) -> dict[str, np.ndarray]:
    """Jump every (gamma_max, omega_c) of the grid [SI] with ``params``; columns in memory.

    Points are in :func:`grid` order; nothing is stored (use :func:`run` for that).
    """
    axes = [Axis('gamma_max', tuple(float(v) for v in gammas)),
            Axis('omega_c', tuple(float(v) for v in omegas))]
    study = make_study({'given': robot_fields(params)}, 'given', axes, omega_e=omega_e,
                       drag=drag, rtol=rtol, atol=atol, chunk_size=chunk_size)
    with engine.running(engine.executor_for(cluster, workers)) as executor:
        return engine.compute(study, executor)


def vertical_to_lateral(cols: Mapping[str, np.ndarray]) -> np.ndarray:
    """Apex rise over |lateral displacement| [-] (NaN where there is none)."""
    dy, dx = cols['apex_dy_m'], cols['apex_dx_m']
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(dx != 0.0, dy / np.abs(dx), np.nan)


def make_study(robots: Mapping[str, Mapping[str, float]], motor: str,
               axes: Sequence[Axis], *, omega_e: float = 900 * DEG, rest: float = 0.0,
               drag: bool = True, rtol: float = 1e-6, atol: float = 1e-9,
               chunk_size: int = CHUNK_SIZE, kind: str = 'sweep',
               samples: Sequence[Mapping[str, float]] = ()) -> Study:
    """Return a study; pulse axes are ordered gamma_max, omega_c, then as given.

    :raises SpecError: for an axis given twice, a missing gamma_max or omega_c axis or a
        chunk size < 1; ParamError for a non-physical robot among the combinations.
    """
    names = [a.name for a in axes]
    for name in set(names):
        if names.count(name) > 1:
            raise SpecError(f'--vary {name} given more than once')
    for name in ('gamma_max', 'omega_c'):
        if name not in names:
            raise SpecError(f'the study needs a {name} axis')
    if chunk_size < 1:
        raise SpecError(f'--chunk-size {chunk_size}: must be >= 1')
    rank = {'gamma_max': 0, 'omega_c': 1}
    ordered = sorted(axes, key=lambda a: (a.is_pulse, rank.get(a.name, 2)))
    study = Study(kind, robots, motor, {'gamma_max': 0.0, 'omega_c': 0.0, 'omega_e': omega_e,
                                         'rest': rest}, tuple(ordered), tuple(samples), drag,
                  rtol, atol, chunk_size)
    check_robots(study)
    return study


def check_robots(study: Study) -> None:
    """Check that every robot of ``study`` is physical, before any work starts.

    RobotParams checks each field on its own (a range per field), so the product of the
    robot axes is physical when each value of each axis is, with every motor in play: that
    is the sum of the axis lengths to build, not their product (5 million robots of two
    axes: 4,500 checks, half a second).

    :raises ParamError: naming the value (and its axis) that is not physical.
    """
    motors = next((a.values for a in study.robot_axes if a.name == MOTOR), (study.motor,))
    for motor in motors:
        base = RobotParams(**study.robots[motor])
        for axis in study.robot_axes:
            if axis.name == MOTOR:
                continue
            for value in dict.fromkeys(axis.values):
                try:
                    replace(base, **{axis.name: float(value)})
                except ParamError as err:
                    raise ParamError(f'--vary {axis.name}: {err}') from None
        for sample in study.samples:
            replace(base, **sample)


def table_columns(out: pathlib.Path) -> tuple[Study, dict[str, np.ndarray]]:
    """Load a finished study's rows as numpy columns, with ``vertical_to_lateral`` and ``drag``."""
    study, table = engine.load_results(out)
    cols = engine.columns(table)
    cols['vertical_to_lateral'] = vertical_to_lateral(cols)
    cols['drag'] = np.full(len(cols['point']), int(study.drag))
    return study, cols


def csv_columns(study: Study) -> tuple[str, ...]:
    """Return the CSV header: :data:`COLUMNS` then the varied robot parameters."""
    extra = tuple(a.column for a in study.robot_axes if a.column not in COLUMNS)
    return COLUMNS + extra + (('rest_s',) if 'rest' in [a.name for a in study.axes] else ())


def write_csv(path: pathlib.Path, study: Study, cols: Mapping[str, np.ndarray]) -> None:
    """Write one row per point with :func:`csv_columns` (floats as repr: exact round trip)."""
    header = csv_columns(study)
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(header)
        data = [cols[c] for c in header]
        for row in zip(*data, strict=True):
            w.writerow([_cell(v) for v in row])


def _cell(v: object) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def read_csv(path: pathlib.Path) -> dict[str, np.ndarray]:
    """Read a sweep CSV back into columns (floats; the motor column as strings)."""
    with open(path, newline='') as f:
        rows = list(csv.DictReader(f))
    names = rows[0].keys() if rows else COLUMNS
    return {c: np.array([r[c] for r in rows]) if c == MOTOR else
            np.array([float(r[c]) for r in rows]) for c in names}


PANELS = (('apex_dy', 'vertical displacement at apex [mm]', 'apex_dy_m', 1e3),
          ('apex_dx', 'lateral displacement at apex [mm] (+ right)', 'apex_dx_m', 1e3),
          ('efficiency', 'efficiency 3 m g dy / W [-]', 'efficiency', 1.0),
          ('vertical_to_lateral', 'vertical-to-lateral ratio dy/|dx| [-]',
           'vertical_to_lateral', 1.0))


def grid_shape(study: Study) -> tuple[list[Axis], list[int]]:
    """Return the axes and shape of the point-order grid (samples, if any, as one axis)."""
    axes = list(study.robot_axes)
    shape = [len(a.values) for a in axes]
    if study.samples:
        axes.append(Axis('sample', tuple(range(len(study.samples)))))
        shape.append(len(study.samples))
    axes += list(study.pulse_axes)
    shape += [len(a.values) for a in study.pulse_axes]
    return axes, shape


def slice_2d(study: Study, values: np.ndarray, x: str, y: str,
             at: Mapping[str, float | str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Reduce a per-point column to a (y, x) grid.

    Axes in ``at`` are fixed at the nearest value, the others reduced by max (NaN-aware).

    :return: x values, y values (SI), the (ny, nx) grid and a note on what was fixed/reduced.
    :raises SpecError: for a plot axis that is not varied, or a categorical one.
    """
    axes, shape = grid_shape(study)
    names = [a.name for a in axes]
    for name in (x, y):
        if name not in names or name in (MOTOR, 'sample'):
            raise SpecError(f'--plot {name}: not a varied numeric axis of this study '
                            f'(varied: {", ".join(a.name for a in study.axes)})')
    if x == y:
        raise SpecError('--plot needs two different axes')
    grid = np.asarray(values, float).reshape(shape)
    notes = []
    # fix first (by index), then reduce the rest by max, from the last axis down
    for k in reversed(range(len(axes))):
        a = axes[k]
        if a.name in (x, y):
            continue
        if a.name in at:
            target = at[a.name]
            idx = a.values.index(target) if a.name == MOTOR else \
                int(np.argmin(np.abs(np.asarray(a.values, float) - float(target))))
            grid = np.take(grid, idx, axis=k)
            notes.append(f'{a.name} = {_label_value(a.name, a.values[idx])}')
        else:
            with np.errstate(all='ignore'):
                empty = np.all(np.isnan(grid), axis=k)
                grid = np.where(empty, np.nan, np.max(np.where(np.isnan(grid), -np.inf, grid),
                                                      axis=k))
            notes.append(f'max over {a.name}')
    rest = [a.name for a in axes if a.name in (x, y)]
    if rest != [y, x]:
        grid = grid.T
    xa, ya = axes[names.index(x)], axes[names.index(y)]
    return np.asarray(xa.values, float), np.asarray(ya.values, float), grid, ', '.join(notes)


def _label_value(name: str, value: float | str) -> str:
    if name in PARAMETERS:
        p = PARAMETERS[name]
        return f'{p.to_cli(float(value)):g} {p.unit}'
    return str(value)


def _axis_label(name: str) -> str:
    p = PARAMETERS[name]
    return f'{name} [{p.unit}]'


def plot_contours(study: Study, cols: Mapping[str, np.ndarray], out_dir: pathlib.Path,
                  x: str = 'omega_c', y: str = 'gamma_max',
                  at: Mapping[str, float | str] | None = None) -> list[pathlib.Path]:
    """Write the four contour PNGs over (x, y) in CLI units, simulated points as grey dots."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    paths = []
    for name, label, column, scale in PANELS:
        xs, ys, z, note = slice_2d(study, cols[column] * scale, x, y, at or {})
        gx, gy = np.meshgrid(PARAMETERS[x].to_cli(xs), PARAMETERS[y].to_cli(ys))
        zm = np.ma.masked_invalid(z)
        fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
        if zm.count() > 3 and np.ptp(zm.compressed()) > 0 and min(z.shape) > 1:
            levels = np.linspace(zm.min(), zm.max(), 15)
            cs = ax.contourf(gx, gy, zm, levels=levels, cmap='viridis')
            ax.contour(gx, gy, zm, levels=levels[::2], colors='k', linewidths=0.4)
            fig.colorbar(cs, ax=ax, label=label)
        ax.plot(gx.ravel(), gy.ravel(), '.', color='0.5', markersize=2,
                label='simulated points')
        ax.set_xlabel(_axis_label(x))
        ax.set_ylabel(_axis_label(y))
        ax.set_title(label + (f'\n({note})' if note else ''), fontsize=9)
        fig.tight_layout()
        path = out_dir / f'sweep_{name}.png'
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


def run(study: Study, out: pathlib.Path, *, cluster: str | None = None,
        workers: int | None = None, resume: bool = False, overwrite: bool = False,
        progress: Callable[[int, int], None] | None = None,
        on_chunk: Callable[[engine.ChunkResult], None] | None = None) -> engine.RunReport:
    """Run ``study`` into ``out`` on the executor ``cluster`` names (None: local processes).

    See :func:`engine.run_study` for ``resume`` and ``overwrite``.
    """
    with engine.running(engine.executor_for(cluster, workers)) as executor:
        return engine.run_study(study, out, executor, resume=resume, overwrite=overwrite,
                                progress=progress, on_chunk=on_chunk)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser (degrees on the command line)."""
    p = argparse.ArgumentParser(prog='sweep', description=__doc__.split('\n')[0])
    p.add_argument('--vary', action='append', default=[], metavar='NAME=START:STOP:STEP',
                   help='vary a parameter (repeatable; CLI units, angles in deg and deg/s): '
                        f'{", ".join(PARAMETERS)}, motor=50:1,75:1,100:1; '
                        'also NAME=V1,V2,... or NAME=VALUE')
    p.add_argument('--fix', action='append', default=[], metavar='NAME=VALUE',
                   help='set a parameter that is not varied (CLI units; repeatable)')
    p.add_argument('--gamma-min', type=float, default=PAPER_GAMMA[0], help='[deg] (default 15)')
    p.add_argument('--gamma-max', type=float, default=PAPER_GAMMA[1], help='[deg] (default 90)')
    p.add_argument('--gamma-step', type=float, default=PAPER_GAMMA[2], help='[deg] (default 5)')
    p.add_argument('--omega-min', type=float, default=PAPER_OMEGA[0],
                   help='omega_C [deg/s] (default 70)')
    p.add_argument('--omega-max', type=float, default=PAPER_OMEGA[1],
                   help='omega_C [deg/s] (default 3850)')
    p.add_argument('--omega-step', type=float, default=PAPER_OMEGA[2],
                   help='[deg/s] (default 70)')
    p.add_argument('--omega-e', type=float, default=900.0,
                   help='extension speed omega_E [deg/s] (default 900, the paper design)')
    add_robot_flags(p)
    add_engine_flags(p, CHUNK_SIZE)
    p.add_argument('--out', default='sweep_out', help='output directory (default sweep_out)')
    p.add_argument('--csv', choices=('auto', 'yes', 'no'), default='auto',
                   help=f'write sweep.csv (auto: up to {CSV_MAX_POINTS} points)')
    p.add_argument('--no-plots', action='store_true', help='no contour plots')
    p.add_argument('--plot', default='omega_c,gamma_max', metavar='X,Y',
                   help='the two varied axes of the contour plots (default omega_c,gamma_max)')
    p.add_argument('--plot-at', action='append', default=[], metavar='NAME=VALUE',
                   help='fix another varied axis for the plots (default: max over it)')
    return p


def study_from_args(args: argparse.Namespace) -> Study:
    """Build the study the flags describe.

    :raises SpecError, ParamError, ValueError: naming the bad flag or value.
    """
    axes = [parse_vary(s) for s in args.vary]
    names = {a.name for a in axes}
    if 'gamma_max' not in names:
        axes.append(range_axis('gamma_max', args.gamma_min, args.gamma_max, args.gamma_step,
                               '--gamma-min/max/step'))
    if 'omega_c' not in names:
        axes.append(range_axis('omega_c', args.omega_min, args.omega_max, args.omega_step,
                               '--omega-min/max/step'))
    if not (math.isfinite(args.omega_e) and args.omega_e > 0):
        raise ParamError(f'--omega-e {args.omega_e}: must be > 0 deg/s')
    fixed = dict(parse_fixed(s) for s in args.fix)
    clash = names & set(fixed)
    if clash:
        raise SpecError(f'--fix {sorted(clash)[0]}: the parameter is also varied')
    motor = str(fixed.pop(MOTOR, args.motor))
    pulse = {k: fixed.pop(k) for k in ('omega_e', 'rest', 'gamma_max', 'omega_c')
             if k in fixed}
    if 'gamma_max' in pulse or 'omega_c' in pulse:
        raise SpecError('--fix gamma_max/omega_c: use --vary NAME=VALUE for one value')
    motors = next((a.values for a in axes if a.name == MOTOR), (motor,))
    robots = robots_for(args, motors, **fixed)
    return make_study(robots, motors[0] if motor not in motors else motor, axes,
                      omega_e=pulse.get('omega_e', args.omega_e * DEG),
                      rest=pulse.get('rest', 0.0), drag=not args.no_drag, rtol=args.rtol,
                      atol=args.atol, chunk_size=args.chunk_size or CHUNK_SIZE)


def describe(study: Study) -> str:
    """One line per axis for the console (CLI units)."""
    parts = []
    for a in study.axes:
        if a.name == MOTOR:
            parts.append(f'motor {",".join(a.values)}')
        else:
            p = PARAMETERS[a.name]
            lo, hi = p.to_cli(min(a.values)), p.to_cli(max(a.values))
            parts.append(f'{a.name} {lo:g}..{hi:g} {p.unit} ({len(a.values)})')
    base = RobotParams(**study.robots[study.motor])
    return (f'{study.kind}: {" x ".join(parts)} = {study.n_points} points in '
            f'{study.n_chunks} chunks; omega_E {math.degrees(study.pulse["omega_e"]):g} deg/s '
            f'(unless varied), drag {"on" if study.drag else "off"}, Kp {base.kp:g} N*m/rad, '
            f'Kd {base.kd:g} N*m*s/rad, motor {study.motor}')


def main(argv: list[str] | None = None) -> int:
    """Run the sweep from the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        out, study = study_for(args, 'sweep', study_from_args, parser)
        plot_axes = tuple(s.strip() for s in args.plot.split(','))
        if len(plot_axes) != 2:
            raise SpecError(f'--plot {args.plot}: expected X,Y')
        x, y = (canonical(n) for n in plot_axes)
        at = dict(parse_fixed(s) for s in args.plot_at)
        numeric = [a.name for a in study.axes if a.name != MOTOR]
        if not args.no_plots and (x not in numeric or y not in numeric or x == y):
            raise SpecError(f'--plot {args.plot}: need two different varied numeric axes '
                            f'(varied: {", ".join(numeric)})')
    except (ParamError, SpecError, StudyError, ValueError) as err:
        print(f'sweep: {err}', file=sys.stderr)
        return 2
    start = time.monotonic()
    report = run_cli(args, 'sweep', study, out, describe)
    if isinstance(report, int):
        return report
    elapsed = time.monotonic() - start
    study, cols = table_columns(out)
    print(f'computed {report.computed} chunks ({report.skipped} already done) in '
          f'{elapsed:.1f} s; wrote {out / engine.RESULTS} ({study.n_points} rows); '
          f'{int(cols["lifted_off"].sum())} points lifted off')
    if args.csv == 'yes' or (args.csv == 'auto' and study.n_points <= CSV_MAX_POINTS):
        write_csv(out / 'sweep.csv', study, cols)
        print(f'wrote {out / "sweep.csv"}')
    k = int(np.nanargmax(cols['apex_dy_m']))
    where = ', '.join(f'{a.name} {_label_value(a.name, cols[a.column][k])}'
                      for a in study.axes)
    print(f'largest rise {cols["apex_dy_m"][k] * 1e3:.1f} mm at {where}')
    if not args.no_plots:
        try:
            paths = plot_contours(study, cols, out, x, y, at)
        except SpecError as err:
            print(f'sweep: {err}', file=sys.stderr)
            return 2
        for path in paths:
            print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
