"""A table of per-operating-point means +- sd as calibration input (pure core).

What a paper or a lab notebook reports: for each operating point (a pulse) and metric, the
mean of n trials and their standard deviation. :func:`read_table` reads such a table (CSV,
docs/calibration.md#tables-of-means), :func:`table_metrics` computes the model's value of
every row, for several parameter sets in one batch, and :func:`calibrate_table` fits
:data:`~trident_sim.studies.identify.FIT_PARAMETERS` to the rows marked ``fit``, each residual
weighted by its standard error ``sd / sqrt(n)``. Rows marked ``predict`` are computed before
and after but kept out of the fit: they test the fitted model.

The covariance is ``max(1, chi2_red) * (J^T J)^-1``: the rows are independent means with
known standard errors, so their scatter need not be estimated from the residuals; when the
model cannot meet the error bars (reduced chi-square above 1) the intervals widen with it.
The 95% intervals use Student's t with (rows - parameters) degrees of freedom.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
import csv
from dataclasses import dataclass, replace
import math
import pathlib
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import t as student_t

from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand
from trident_sim.dynamics import hanging_theta
from trident_sim.integrator import BatchIntegrator, PulseArrays, rest_state, slips
from trident_sim.params import ParamError, RobotParams
from trident_sim.point_params import PointParams
from trident_sim.studies.identify import (
    FD_STEP,
    START_INSIDE,
    FitError,
    _check_names,
    _describe,
    _uncertainty,
    fd_steps,
)
from trident_sim.studies.recordings import RecordingError

# metric -> (unit, what the model computes)
METRICS: dict[str, tuple[str, str]] = {
    'apex_dy': ('m', 'head rise at the first apex of one jump from hanging rest'),
    'apex_dx': ('m', 'head lateral displacement at that apex (wall +x)'),
    'net_dy': ('m', 'apex rise less the slip of that landing'),
    'efficiency': ('-', '3 m g apex_dy / signed motor work to the apex'),
    'specific_resistance': ('-', '1 / efficiency'),
    'climb_speed': ('m/s', 'vertical head speed over CLIMB_PULSES pulses, omega_c sign '
                           'alternating (the vertical regime)'),
    'climb_specific_resistance': ('-', 'signed motor work / (3 m g rise) over that climb'),
    'lateral_speed': ('m/s', '|lateral head speed| over CLIMB_PULSES pulses of one sign'),
}
JUMP_METRICS = ('apex_dy', 'apex_dx', 'net_dy', 'efficiency', 'specific_resistance')
CLIMB_METRICS = ('climb_speed', 'climb_specific_resistance', 'lateral_speed')
CLIMB_PULSES = 4  # two strides of the vertical regime, from hanging rest
TABLE_COLUMNS = ('gamma_max', 'omega_c', 'omega_e', 'rest_time', 'metric', 'mean', 'sd', 'n')
TABLE_OPTIONAL = ('role', 'source', 'label')
ROLES = ('fit', 'predict')


@dataclass(frozen=True)
class TableRow:
    """One operating point's metric: the mean and sd of n trials, SI units."""

    pulse: Pulse
    metric: str
    mean: float
    sd: float
    n: int
    role: str = 'fit'  # 'fit': in the residuals; 'predict': computed, held out of the fit
    source: str = ''  # where the value comes from (e.g. the paper's section or figure)
    label: str = ''

    @property
    def se(self) -> float:
        """Return the standard error of the mean, ``sd / sqrt(n)``."""
        return self.sd / math.sqrt(self.n)

    def describe(self) -> str:
        """Return a short name: the label, else the metric at its pulse (degrees)."""
        p = self.pulse
        return self.label or (f'{self.metric} at {math.degrees(p.gamma_max):.0f} deg, '
                              f'{math.degrees(p.omega_c):+.0f}/{math.degrees(p.omega_e):.0f} '
                              f'deg/s, rest {p.rest_time:.3g} s')


def read_table(path: str | pathlib.Path) -> list[TableRow]:
    """Read a table of means (CSV): columns by header name, SI units, ``#`` lines skipped.

    Required: ``gamma_max`` [rad], ``omega_c`` [rad/s, signed], ``omega_e`` [rad/s],
    ``rest_time`` [s], ``metric`` (:data:`METRICS`), ``mean``, ``sd`` (>= 0, in the metric's
    unit), ``n`` (trials, >= 1); optional ``role`` (fit or predict), ``source``, ``label``.

    :raises RecordingError: a missing file or column, an unknown metric or role, a cell that
        is not a number, a non-physical pulse, sd <= 0 or n < 1 (the line named).
    """
    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding='utf-8-sig')
    except FileNotFoundError:
        raise RecordingError(f'{path}: no such table') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f'{path}: cannot read the table: {exc}') from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1)
             if line.strip() and not line.lstrip().startswith('#')]
    if not lines:
        raise RecordingError(f'{path}: the table is empty (expected a header '
                             f'{",".join(TABLE_COLUMNS)} and one row per mean)')
    hn, header = lines[0][0], [c.strip() for c in next(csv.reader([lines[0][1]]))]
    missing = [c for c in TABLE_COLUMNS if c not in header]
    if missing:
        raise RecordingError(f'{path}:{hn}: the table header lacks {", ".join(missing)} (has '
                             f'{", ".join(header)}; SI units: rad, rad/s, s)')
    unknown = [c for c in header if c not in TABLE_COLUMNS + TABLE_OPTIONAL]
    if unknown:
        raise RecordingError(f'{path}:{hn}: unknown table column {", ".join(unknown)} '
                             f'(known: {", ".join(TABLE_COLUMNS + TABLE_OPTIONAL)})')
    rows = []
    for n, line in lines[1:]:
        cells = [c.strip() for c in next(csv.reader([line]))]
        if len(cells) != len(header):
            raise RecordingError(f'{path}:{n}: {len(cells)} cells, the header has '
                                 f'{len(header)}')
        row = dict(zip(header, cells, strict=True))
        values = {}
        for col in ('gamma_max', 'omega_c', 'omega_e', 'rest_time', 'mean', 'sd', 'n'):
            try:
                values[col] = float(row[col])
            except ValueError:
                raise RecordingError(f'{path}:{n}: {col} {row[col]!r} is not a number') \
                    from None
            if not math.isfinite(values[col]):
                raise RecordingError(f'{path}:{n}: {col} is {row[col]}: must be finite')
        if row['metric'] not in METRICS:
            raise RecordingError(f'{path}:{n}: unknown metric {row["metric"]!r} (known: '
                                 f'{", ".join(METRICS)})')
        role = row.get('role') or 'fit'
        if role not in ROLES:
            raise RecordingError(f'{path}:{n}: role {role!r}: must be fit or predict')
        if values['sd'] <= 0.0:
            raise RecordingError(f'{path}:{n}: sd = {row["sd"]}: must be > 0 (the residual '
                                 'is weighted by sd / sqrt(n))')
        if values['n'] < 1 or values['n'] != int(values['n']):
            raise RecordingError(f'{path}:{n}: n = {row["n"]}: must be an integer >= 1')
        pulse = Pulse(values['gamma_max'], values['omega_c'], values['omega_e'],
                      values['rest_time'], id=len(rows))
        try:
            PulseCommand(pulse)
        except ParamError as exc:
            raise RecordingError(f'{path}:{n}: {exc}') from None
        rows.append(TableRow(pulse, row['metric'], values['mean'], values['sd'],
                             int(values['n']), role, row.get('source', ''),
                             row.get('label', '')))
    return rows


def _pulse_key(p: Pulse) -> tuple[float, float, float, float]:
    return (p.gamma_max, p.omega_c, p.omega_e, p.rest_time)


def table_metrics(variants: Sequence[RobotParams], rows: Sequence[TableRow], *,
                  rtol: float = 1e-6, atol: float = 1e-9) -> np.ndarray:
    """Return the model's value of every row under each parameter set, (V, R).

    All single-jump rows of all variants are one 'apex' batch (one point per distinct pulse
    and variant); the climbing rows are CLIMB_PULSES batched 'climb' runs, each pulse
    starting where the previous one ended (trident_sim.model.simulate_climb, batched).

    :raises FloatingPointError: if the integration fails.
    """
    nv = len(variants)
    out = np.full((nv, len(rows)), math.nan)
    jump_rows = [k for k, r in enumerate(rows) if r.metric in JUMP_METRICS]
    climb_rows = [k for k, r in enumerate(rows) if r.metric in CLIMB_METRICS]
    for ks, fill in ((jump_rows, _jump_values), (climb_rows, _climb_values)):
        if not ks:
            continue
        keys = list(dict.fromkeys(_pulse_key(rows[k].pulse) for k in ks))
        if fill is _climb_values:
            keys = list(dict.fromkeys((*_pulse_key(rows[k].pulse), rows[k].metric
                                       == 'lateral_speed') for k in ks))
        values = fill(variants, keys, rtol, atol)  # {key: (V, metrics dict)}
        for k in ks:
            r = rows[k]
            key = _pulse_key(r.pulse)
            if fill is _climb_values:
                key = (*key, r.metric == 'lateral_speed')
            out[:, k] = values[key][r.metric]
    return out


def _points(variants: Sequence[RobotParams], m: int) -> PointParams | None:
    return None if len(variants) == 1 else PointParams.of([v for v in variants
                                                          for _ in range(m)])


def _jump_values(variants: Sequence[RobotParams], keys: list, rtol: float, atol: float
                 ) -> dict:
    nv, m = len(variants), len(keys)
    arr = np.array(keys, float)
    pulses = PulseArrays(*(np.tile(arr[:, c], nv) for c in range(4)))
    y0 = rest_state(nv * m, hanging_theta())
    res = BatchIntegrator(variants[0], rtol=rtol, atol=atol).run(
        pulses, y0, mode='apex', points=_points(variants, m))
    ya = res.apex_y
    lifted = ~np.isnan(res.liftoff_time) & ~np.isnan(res.apex_time)
    dy = np.where(lifted, ya[:, 1] - y0[:, 1], 0.0)
    dx = np.where(lifted, ya[:, 0] - y0[:, 0], 0.0)
    work = np.where(lifted, ya[:, 10], math.nan)
    p0 = variants[0]
    eta = np.where(lifted & (work > 0.0), p0.total_mass * p0.g * dy / np.where(
        work > 0.0, work, 1.0), np.where(lifted, math.nan, 0.0))
    slip = np.repeat([v.slip for v in variants], m)
    net = dy - np.where(lifted & slips(dy, p0), slip, 0.0)
    with np.errstate(divide='ignore'):
        sr = np.where(eta > 0.0, 1.0 / np.where(eta > 0.0, eta, 1.0), math.inf)
    figures = {'apex_dy': dy, 'apex_dx': dx, 'net_dy': net, 'efficiency': eta,
               'specific_resistance': sr}
    return {key: {name: v.reshape(nv, m)[:, i] for name, v in figures.items()}
            for i, key in enumerate(keys)}


def _climb_values(variants: Sequence[RobotParams], keys: list, rtol: float, atol: float
                  ) -> dict:
    nv, m = len(variants), len(keys)
    arr = np.array([k[:4] for k in keys], float)
    same_sign = np.array([k[4] for k in keys], bool)
    integ = BatchIntegrator(variants[0], rtol=rtol, atol=atol)
    points = _points(variants, m)
    y = rest_state(nv * m, hanging_theta())
    y_start = y.copy()
    elapsed = np.zeros(nv * m)
    work = np.zeros(nv * m)
    for k in range(CLIMB_PULSES):
        sign = np.where(same_sign | (k % 2 == 0), 1.0, -1.0)
        pulses = PulseArrays(np.tile(arr[:, 0], nv), np.tile(arr[:, 1] * sign, nv),
                             np.tile(arr[:, 2], nv), np.tile(arr[:, 3], nv))
        y[:, 10:12] = 0.0
        res = integ.run(pulses, y, mode='climb', points=points)
        if np.any(res.flight):
            raise FloatingPointError('a climbing pulse is still in flight 0.25 s after its '
                                     'end')
        elapsed += res.t
        work += res.y[:, 10]
        y = res.y.copy()
    rise = y[:, 1] - y_start[:, 1]
    p0 = variants[0]
    with np.errstate(divide='ignore', invalid='ignore'):
        sr = np.where(rise > 0.0, work / (p0.total_mass * p0.g * rise), math.inf)
    figures = {'climb_speed': rise / elapsed,
               'lateral_speed': np.abs(y[:, 0] - y_start[:, 0]) / elapsed,
               'climb_specific_resistance': sr}
    return {key: {name: v.reshape(nv, m)[:, i] for name, v in figures.items()}
            for i, key in enumerate(keys)}


@dataclass
class TableFit:
    """The result of a table fit: estimates, uncertainty, and every row before and after.

    Its ``names``, ``ci95``, ``not_identifiable`` and ``params`` are those of a
    :class:`~trident_sim.studies.identify.Calibration`, so the calibrate CLI writes the same
    overlay from it.
    """

    names: list[str]
    units: list[str]
    initial: np.ndarray
    estimate: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    warnings: list[str]
    not_identifiable: list[str]
    rows: list[TableRow]
    before: np.ndarray  # (R,) the model's value of each row at the start
    after: np.ndarray  # (R,) ... at the estimate
    cost_before: float
    cost_after: float
    reduced_chi2: float
    n_residuals: int
    t95: float
    evaluations: int
    elapsed: float
    params: RobotParams
    base: RobotParams

    @property
    def ci95(self) -> np.ndarray:
        """Return (P, 2) 95% confidence intervals."""
        return np.column_stack([self.estimate - self.t95 * self.std,
                                self.estimate + self.t95 * self.std])


def calibrate_table(base: RobotParams, rows: Sequence[TableRow], fit: Sequence[str], *,
                    rtol: float = 1e-6, max_evaluations: int = 100,
                    progress: Callable[[int, float], None] | None = None) -> TableFit:
    """Fit ``fit`` to the table's 'fit' rows, each residual (model - mean) / (sd / sqrt(n)).

    :raises ParamError: an unknown parameter, or no more fitted rows than parameters.
    :raises FitError: a failed simulation, a non-finite model value, or no convergence.
    """
    specs = _check_names(fit)
    used = [k for k, r in enumerate(rows) if r.role == 'fit']
    if len(used) < len(specs):
        raise ParamError(f'{len(used)} fitted rows for {len(specs)} parameters: the table '
                         'needs at least one row per fitted parameter')
    se = np.array([rows[k].se for k in used])
    mean = np.array([rows[k].mean for k in used])
    x0 = np.array([p.value(base) for p in specs])
    typical = np.array([p.typical for p in specs])
    lo = np.array([p.lo for p in specs]) / typical + 1.0
    hi = np.array([p.hi for p in specs]) / typical + 1.0
    u0 = np.clip(x0 / typical + 1.0, lo + START_INSIDE, hi - START_INSIDE)
    calls = [0]

    def robot(u: np.ndarray) -> RobotParams:
        p = base
        for spec, value in zip(specs, (u - 1.0) * typical, strict=True):
            p = spec.apply(p, base, float(value))
        return p

    fitted = [rows[k] for k in used]
    evaluated: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def all_rows(u: np.ndarray) -> np.ndarray:
        # The held-out rows too: only at the start and the estimate (a climb costs).
        try:
            return table_metrics([robot(u)], rows, rtol=rtol, atol=rtol * 1e-3)[0]
        except (FloatingPointError, ParamError) as exc:
            raise FitError(f'simulation failed at {_describe(specs, (u - 1.0) * typical)}: '
                           f'{exc}') from None

    def evaluate(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = u.tobytes()
        if key in evaluated:
            return evaluated[key]
        calls[0] += 1
        steps = fd_steps(u, lo, hi, FD_STEP)
        probes = [u] + [u + np.eye(u.size)[k] * steps[k] for k in range(u.size)]
        try:
            values = table_metrics([robot(x) for x in probes], fitted, rtol=rtol,
                                   atol=rtol * 1e-3)
        except (FloatingPointError, ParamError) as exc:
            raise FitError(f'simulation failed at {_describe(specs, (u - 1.0) * typical)}: '
                           f'{exc}') from None
        r_all = (values - mean) / se
        if not np.all(np.isfinite(r_all)):
            bad = [fitted[k].describe() for k in np.flatnonzero(~np.isfinite(r_all[0]))]
            raise FitError(f'non-finite model values at {_describe(specs, (u - 1.0) * typical)}'
                           f': {"; ".join(bad) or "a Jacobian step"} (no lift-off?)')
        jac = np.column_stack([(r_all[k + 1] - r_all[0]) / steps[k] for k in range(u.size)])
        if len(evaluated) >= 8:
            evaluated.pop(next(iter(evaluated)))
        evaluated[key] = (r_all[0], jac)
        if progress is not None:
            progress(calls[0], 0.5 * float(r_all[0] @ r_all[0]))
        return evaluated[key]

    started = time.perf_counter()
    r0, _ = evaluate(u0)
    res = least_squares(lambda u: evaluate(u)[0], u0, jac=lambda u: evaluate(u)[1],
                        bounds=(lo, hi), x_scale=1.0, ftol=1e-6, xtol=1e-6, gtol=1e-8,
                        max_nfev=max_evaluations, method='trf')
    if res.status <= 0:
        raise FitError(f'the fit did not converge in {res.nfev} evaluations ({res.message}); '
                       f'at {_describe(specs, (res.x - 1.0) * typical)}')
    m, n = res.fun.size, len(specs)
    dof = m - n
    chi2 = 2.0 * res.cost / dof if dof > 0 else math.nan
    scale = max(1.0, chi2) if dof > 0 else 1.0
    std_u, corr, warnings, flagged = _uncertainty(res.jac, res.fun, None,
                                                  [p.name for p in specs], scale)
    before, after = all_rows(u0), all_rows(res.x)
    estimate = (res.x - 1.0) * typical
    for k, spec in enumerate(specs):
        if res.active_mask[k] != 0 and spec.name not in flagged:
            warnings.append(f'{spec.name} ended at its bound {estimate[k]:.6g}: the interval '
                            'ignores the bound')
    if dof == 0:
        warnings.append(f'{m} fitted rows for {n} parameters: the fit is exact, the '
                        'intervals come from the error bars alone')
    elif chi2 > 4.0:
        warnings.append(f'reduced chi-square {chi2:.1f}: the model cannot meet the error bars '
                        'of the fitted rows; the intervals are widened by its square root')
    for k in used:
        r = rows[k]
        z = (after[k] - r.mean) / r.se
        if abs(z) > 3.0:
            warnings.append(f'{r.describe()}: fitted value {after[k]:.4g} is {z:+.1f} standard '
                            f'errors from the mean {r.mean:.4g} (sd {r.sd:.3g}, n {r.n})')
    t95 = float(student_t.ppf(0.975, dof)) if dof > 0 else 1.959964
    return TableFit([p.name for p in specs], [p.unit for p in specs], (u0 - 1.0) * typical,
                    estimate, std_u * typical, corr, warnings, flagged, list(rows),
                    np.asarray(before), np.asarray(after), 0.5 * float(r0 @ r0),
                    float(res.cost), chi2, m, t95, calls[0], time.perf_counter() - started,
                    robot(res.x), base)


def write_table(path: str | pathlib.Path, rows: Sequence[TableRow]) -> None:
    """Write rows as a table :func:`read_table` reads (full float precision)."""
    lines = ['# Trident table of means: SI units (rad, rad/s, s; the metric in its unit)',
             ','.join(TABLE_COLUMNS + TABLE_OPTIONAL)]
    for r in rows:
        p = r.pulse
        cells = [repr(float(v)) for v in (p.gamma_max, p.omega_c, p.omega_e, p.rest_time)]
        cells += [r.metric, repr(float(r.mean)), repr(float(r.sd)), str(r.n), r.role,
                  _cell(r.source), _cell(r.label)]
        lines.append(','.join(cells))
    pathlib.Path(path).write_text('\n'.join(lines) + '\n')


def _cell(text: str) -> str:
    return f'"{text}"' if (',' in text or '"' in text) else text


def synthetic_rows(params: RobotParams, spec: Sequence[tuple[Pulse, str, float, int, str]],
                   rng: np.random.Generator) -> list[TableRow]:
    """Return rows as a lab would tabulate ``params``' model: each mean drawn within its se.

    ``spec``: (pulse, metric, sd, n, role) per row; the mean is the model's value plus a
    normal draw of sd / sqrt(n) (tests and the benchmark).
    """
    rows = [TableRow(p, metric, 0.0, sd, n, role) for p, metric, sd, n, role in spec]
    values = table_metrics([params], rows, rtol=1e-8, atol=1e-11)[0]
    return [replace(r, mean=float(v + rng.normal(0.0, r.se)))
            for r, v in zip(rows, values, strict=True)]
