"""Regenerate ``config/displacement_table.yaml`` with trident_sim's ``sweep``.

Run from the workspace root (one simulated jump per grid point, a few seconds)::

    python -m trident_gait.tools.make_table --out src/trident_gait/config/displacement_table.yaml

which runs ``ros2 run trident_sim sweep`` on the grid below and converts its ``sweep.csv``;
``--sweep-csv PATH`` converts a sweep made by hand (it must be a full gamma_max x omega_c grid).
``--params paper_fit`` makes the table of a robot profile (docs/model.md#profiles), the sweep
run with that profile; ``gait_node``'s ``displacement_table`` parameter then plans ``steer``
with it.

``--spread PATH`` adds the spread of a ``ros2 run trident_sim uncertainty`` study on the same
grid (its ``uncertainty.csv``): ``dx_std`` and ``dy_std``, the standard deviation per pulse [m]
of the apex lateral displacement and of the net rise, arrays shaped like ``dx``/``dy``.
``--means-from TABLE`` keeps an existing table's ``dx``/``dy`` (no sweep) and only adds the
spread::

    python -m trident_gait.tools.make_table --means-from src/trident_gait/config/\
displacement_table.yaml --spread uncertainty_out/uncertainty.csv --out table.yaml

``--map`` writes the shaped planner's continuous displacement map instead
(``config/displacement_map.yaml``, read by :mod:`trident_gait.displacement_map`): one
``ros2 run trident_sim uncertainty`` Monte Carlo study over the pulse limits (gamma_max x
|omega_c| x omega_e, :data:`MAP_GRID`) with the robot parameters the model is least sure of
drawn from :data:`MAP_INTERVALS`; the map's dx/dy are the mean over the robots and dx_std/dy_std
their standard deviation::

    python -m trident_gait.tools.make_table --map --out src/trident_gait/config/\
displacement_map.yaml
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
import csv
import math
import pathlib
import sys
import tempfile

import numpy as np
import yaml

from trident_gait.displacement import DisplacementTable, TableError, load_table
from trident_gait.regimes import PAPER_OMEGA_E

COMMAND = 'python -m trident_gait.tools.make_table --out src/trident_gait/config/' \
    'displacement_table.yaml'
# Grid covering the regimes (50 and 90 deg; 1000 and 2000 deg/s) and CUSTOM's usual range [deg].
GAMMA = (30.0, 90.0, 20.0)  # min, max, step
OMEGA = (500.0, 2500.0, 500.0)  # [deg/s]


MAP_COMMAND = 'python -m trident_gait.tools.make_table --map --out src/trident_gait/config/' \
    'displacement_map.yaml'
# The map's design grid, CLI units (deg, deg/s): up to the joint limit and the 75:1 motor's
# no-load speed (2460 deg/s); below 25 deg a pulse barely lifts off.
MAP_GRID = ('gamma_max=25:90:5', 'omega_c=250:2450:200', 'omega_e=600:1200:300')
# Uniform intervals (CLI units: N, m) of what the model is least sure of: the drag per link
# (paper: 0.08 N lateral, 0.45 N vertical; +-25 %), and the slip per landing
# (the robot slips about 5 mm, paper).
MAP_INTERVALS = ('c_x=0.06:0.10', 'c_y=0.34:0.56', 'slip=0.002:0.008')
MAP_SAMPLES = 8


class SweepCsvError(ValueError):
    """The sweep CSV is missing, lacks a column or is not a full grid."""


def sweep_args(out: pathlib.Path, omega_e_deg: float, motor: str,
               params: str | None = None) -> list[str]:
    """Return the ``sweep`` command-line arguments for the table's grid.

    :param params: robot profile name or overlay path (docs/model.md#profiles); None: none.
    """
    robot = [] if params is None else ['--params', params]
    return ['--gamma-min', f'{GAMMA[0]:g}', '--gamma-max', f'{GAMMA[1]:g}',
            '--gamma-step', f'{GAMMA[2]:g}', '--omega-min', f'{OMEGA[0]:g}',
            '--omega-max', f'{OMEGA[1]:g}', '--omega-step', f'{OMEGA[2]:g}',
            '--omega-e', f'{omega_e_deg:g}', '--motor', motor, *robot, '--out', str(out),
            '--no-plots', '--quiet']


def table_from_sweep(path: pathlib.Path) -> DisplacementTable:
    """Read a sweep CSV (gamma_max_rad, omega_c_rad_s, apex_dx_m, net_dy_m columns) as a table.

    :raises SweepCsvError: missing file or column, or not a full grid of positive omega_c.
    """
    try:
        with open(path, newline='') as f:
            rows = list(csv.DictReader(f))
        g = np.array([float(r['gamma_max_rad']) for r in rows])
        w = np.array([float(r['omega_c_rad_s']) for r in rows])
        dx = np.array([float(r['apex_dx_m']) for r in rows])
        dy = np.array([float(r['net_dy_m']) for r in rows])
    except FileNotFoundError:
        raise SweepCsvError(f'sweep CSV {path} not found') from None
    except KeyError as err:
        raise SweepCsvError(f'sweep CSV {path} lacks the column {err}') from None
    gs, ws = np.unique(g), np.unique(w)
    if len(rows) != gs.size * ws.size:
        raise SweepCsvError(f'sweep CSV {path}: {len(rows)} rows do not form a '
                            f'{gs.size} x {ws.size} grid')
    grid_dx, grid_dy = np.full((gs.size, ws.size), np.nan), np.full((gs.size, ws.size), np.nan)
    i, j = np.searchsorted(gs, g), np.searchsorted(ws, w)
    grid_dx[i, j], grid_dy[i, j] = dx, dy
    # rounded for a readable file: 1 um is far below the robot's scatter
    return DisplacementTable(gamma_max=gs.round(6), omega_c=ws.round(6), dx=grid_dx.round(6),
                             dy=grid_dy.round(6))


def spread_from_uncertainty(path: pathlib.Path, table: DisplacementTable
                            ) -> tuple[np.ndarray, np.ndarray]:
    """Return (dx_std, dy_std) [m] on ``table``'s grid from an ``uncertainty.csv``.

    :raises SweepCsvError: missing file or column, or a grid that is not ``table``'s.
    """
    from trident_sim.studies.uncertainty import read_summary

    try:
        s = read_summary(path)
    except FileNotFoundError:
        raise SweepCsvError(f'uncertainty CSV {path} not found') from None
    except KeyError as err:
        raise SweepCsvError(f'uncertainty CSV {path} lacks the column {err}') from None
    shape = (table.gamma_max.size, table.omega_c.size)
    i = np.searchsorted(table.gamma_max, s['gamma_max_rad'] - 1e-6)
    j = np.searchsorted(table.omega_c, s['omega_c_rad_s'] - 1e-6)
    ok = (i < shape[0]) & (j < shape[1])
    ok[ok] &= (np.abs(table.gamma_max[i[ok]] - s['gamma_max_rad'][ok]) < 1e-6) & \
        (np.abs(table.omega_c[j[ok]] - s['omega_c_rad_s'][ok]) < 1e-6)
    if not ok.all() or len(ok) != shape[0] * shape[1]:
        raise SweepCsvError(f"uncertainty CSV {path}: its design grid is not the table's "
                            f'{shape[0]} x {shape[1]} gamma_max x omega_c grid')
    dx_std, dy_std = np.full(shape, np.nan), np.full(shape, np.nan)
    dx_std[i, j], dy_std[i, j] = s['dx_std_m'], s['net_dy_std_m']
    return dx_std.round(6), dy_std.round(6)


HEADER = """\
# Displacement per pulse, made with trident_sim's sweep (one simulated jump from hanging rest
# per point, drag on, slip 0). Regenerate with:
#   {command}
# gamma_max [rad] ({g}) deg, omega_c [rad/s] ({w}) deg/s,
# positive omega_c = jump left. dx [m]: head lateral displacement at the apex for positive
# omega_c (mirrored for negative); dy [m]: net head rise of the jump.
"""
SPREAD_HEADER = """\
# dx_std, dy_std [m]: standard deviation per pulse of dx and dy over the uncertain parameters
# ({source}).
"""


def write_table(table: DisplacementTable, out: pathlib.Path, source: str,
                spread: tuple[np.ndarray, np.ndarray, str] | None = None) -> None:
    """Write ``table`` as YAML with its provenance (and ``dx_std``/``dy_std`` from ``spread``)."""
    data = {'provisional': False, 'command': COMMAND, 'source': source,
            'gamma_max': table.gamma_max.tolist(), 'omega_c': table.omega_c.tolist(),
            'dx': table.dx.tolist(), 'dy': table.dy.tolist()}
    header = HEADER.format(command=COMMAND,
                           g=', '.join(f'{math.degrees(v):.0f}' for v in table.gamma_max),
                           w=', '.join(f'{math.degrees(v):.0f}' for v in table.omega_c))
    if spread is not None:
        dx_std, dy_std, spread_source = spread
        data.update(spread_source=spread_source, dx_std=dx_std.tolist(),
                    dy_std=dy_std.tolist())
        header += SPREAD_HEADER.format(source=spread_source)
    out.write_text(header + yaml.safe_dump(data, default_flow_style=None, sort_keys=False))


def map_from_uncertainty(path: pathlib.Path) -> dict[str, object]:
    """Return the map's fields (axes and (G, W, E) arrays) from an ``uncertainty.csv``.

    :raises SweepCsvError: missing file or column, or not a full gamma x omega_c x omega_e grid.
    """
    from trident_sim.studies.uncertainty import read_summary

    try:
        s = read_summary(path)
    except FileNotFoundError:
        raise SweepCsvError(f'uncertainty CSV {path} not found') from None
    except KeyError as err:
        raise SweepCsvError(f'uncertainty CSV {path} lacks the column {err}') from None
    cols = ('gamma_max_rad', 'omega_c_rad_s', 'omega_e_rad_s')
    axes = [np.unique(s[c].round(9)) for c in cols]
    shape = tuple(a.size for a in axes)
    if len(s['gamma_max_rad']) != math.prod(shape):
        raise SweepCsvError(f'uncertainty CSV {path}: {len(s["gamma_max_rad"])} rows do not '
                            f'form a {" x ".join(map(str, shape))} grid')
    index = tuple(np.searchsorted(a, s[c].round(9)) for a, c in zip(axes, cols, strict=True))
    out: dict[str, object] = {'gamma_max': axes[0].round(6).tolist(),
                              'omega_c': axes[1].round(6).tolist(),
                              'omega_e': axes[2].round(6).tolist()}
    for name, col in (('dx', 'dx_mean_m'), ('dy', 'net_dy_mean_m'), ('dx_std', 'dx_std_m'),
                      ('dy_std', 'net_dy_std_m')):
        grid = np.full(shape, np.nan)
        grid[index] = s[col]
        if not np.all(np.isfinite(grid)):
            raise SweepCsvError(f'uncertainty CSV {path}: {name} has NaN (a pulse that never '
                                'lifted off in every sample?)')
        out[name] = grid.round(6).tolist()
    return out


MAP_HEADER = """\
# Continuous displacement map of the shaped-pulse planner: per pulse shape, the mean and the
# standard deviation of the head's displacement over {samples} robots drawn from {intervals}
# (trident_sim uncertainty study, drag on). Regenerate with:
#   {command}
# Axes gamma_max [rad], |omega_c| [rad/s], omega_e [rad/s]; arrays [gamma][omega_c][omega_e].
# Positive omega_c = jump left. dx [m]: head lateral displacement at the apex for positive
# omega_c (mirrored for negative); dy [m]: net head rise (after the slip).
"""


def make_map(out: pathlib.Path, samples: int = MAP_SAMPLES, workers: int | None = None,
             csv_path: pathlib.Path | None = None) -> int:
    """Run the map's uncertainty study (or convert ``csv_path``) and write the map."""
    from trident_sim.studies import uncertainty

    run = [*(a for v in MAP_GRID for a in ('--vary', v)),
           *(a for v in MAP_INTERVALS for a in ('--interval', v)),
           '--samples', str(samples), '--seed', '1', '--quiet']
    if workers is not None:
        run += ['--workers', str(workers)]
    with tempfile.TemporaryDirectory() as tmp:
        if csv_path is None:
            if uncertainty.main([*run, '--out', tmp]) != 0:
                print('make_table: the uncertainty study failed', file=sys.stderr)
                return 1
            csv_path = pathlib.Path(tmp) / 'uncertainty.csv'
        try:
            fields = map_from_uncertainty(csv_path)
        except SweepCsvError as err:
            print(f'make_table: {err}', file=sys.stderr)
            return 1
    source = 'ros2 run trident_sim uncertainty ' + ' '.join(run)
    data = {'provisional': False, 'command': MAP_COMMAND, 'source': source, **fields}
    header = MAP_HEADER.format(samples=samples, intervals=', '.join(MAP_INTERVALS),
                               command=MAP_COMMAND)
    out.write_text(header + yaml.safe_dump(data, default_flow_style=None, sort_keys=False,
                                           width=99))
    print(f'wrote {out}', file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=pathlib.Path, required=True, help='YAML file to write')
    parser.add_argument('--sweep-csv', type=pathlib.Path, help='convert this sweep.csv instead')
    parser.add_argument('--omega-e-deg', type=float, default=math.degrees(PAPER_OMEGA_E),
                        help='extension rate [deg/s] of the sweep')
    parser.add_argument('--motor', default='75:1', help='trident_sim motor preset')
    parser.add_argument('--params', default=None,
                        help='robot profile (printed, paper_fit) or robot-file overlay of the '
                        'sweep (docs/model.md#profiles); default: the robot file')
    parser.add_argument('--spread', type=pathlib.Path,
                        help='uncertainty.csv of trident_sim uncertainty: add dx_std/dy_std')
    parser.add_argument('--means-from', type=pathlib.Path,
                        help="keep this table's dx/dy (no sweep); use with --spread")
    parser.add_argument('--map', action='store_true',
                        help="write the shaped planner's displacement map (uncertainty study "
                             'over the pulse limits) instead of the table')
    parser.add_argument('--samples', type=int, default=MAP_SAMPLES,
                        help='--map: robots drawn per pulse shape')
    parser.add_argument('--workers', type=int, default=None, help='--map: study processes')
    parser.add_argument('--uncertainty-csv', type=pathlib.Path,
                        help='--map: convert this uncertainty.csv instead of running the study')
    args = parser.parse_args(argv)
    if args.params is not None and (args.map or args.means_from or args.sweep_csv):
        parser.error('--params applies to the sweep this tool runs: not with --map, '
                     '--means-from or --sweep-csv (run those studies with --params)')
    if args.map:
        return make_map(args.out, args.samples, args.workers, args.uncertainty_csv)
    if args.means_from is not None:
        return _add_spread(args)
    csv_path = args.sweep_csv
    with tempfile.TemporaryDirectory() as tmp:
        if csv_path is None:
            from trident_sim.studies import sweep

            run = sweep_args(pathlib.Path(tmp), args.omega_e_deg, args.motor, args.params)
            if sweep.main(run) != 0:
                print('make_table: the sweep failed', file=sys.stderr)
                return 1
            csv_path = pathlib.Path(tmp) / 'sweep.csv'
            source = 'ros2 run trident_sim sweep ' + ' '.join(run[:-4]) + ' --no-plots'
            args.motor = ''
        else:
            source = f'trident_sim sweep CSV {csv_path}'
        try:
            table = table_from_sweep(csv_path)
        except SweepCsvError as err:
            print(f'make_table: {err}', file=sys.stderr)
            return 1
        spread = None
        if args.spread is not None:
            try:
                spread = (*spread_from_uncertainty(args.spread, table),
                          f'trident_sim uncertainty {args.spread}')
            except SweepCsvError as err:
                print(f'make_table: {err}', file=sys.stderr)
                return 1
    write_table(table, args.out, source + (f' (motor {args.motor})' if args.motor else ''),
                spread)
    print(f'wrote {args.out}', file=sys.stderr)
    return 0


def _add_spread(args: argparse.Namespace) -> int:
    """Write ``--means-from``'s table with the spread of ``--spread`` added."""
    if args.spread is None:
        print('make_table: --means-from needs --spread', file=sys.stderr)
        return 2
    try:
        table = load_table(args.means_from)
        dx_std, dy_std = spread_from_uncertainty(args.spread, table)
        source = yaml.safe_load(args.means_from.read_text()).get('source', str(args.means_from))
    except (TableError, SweepCsvError) as err:
        print(f'make_table: {err}', file=sys.stderr)
        return 1
    write_table(table, args.out, source, (dx_std, dy_std, f'trident_sim uncertainty '
                                          f'{args.spread}'))
    print(f'wrote {args.out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
