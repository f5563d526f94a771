"""``ros2 run trident_sim reproduce --out DIR``: the paper's numeric claims against this model.

    ros2 run trident_sim reproduce --out DIR [--profiles printed,paper_fit] [--only ID,...]
                                             [--claims FILE] [--no-plots]

Each claim of the paper (``config/paper_claims.yaml``: the value, its error bar, its place in
the paper) becomes a row: the paper's value, this model's value under each robot profile, their
ratio and a verdict, and whether the paper_fit profile was fitted to it or predicts it. Writes
``claims.csv``, ``report.md`` and its figures (PNG) to DIR. The library API is
:func:`reproduce`; docs/reproduction/report.md is its output, committed.

Besides the experiments and the paper's model results: the paper's parameter variation
(``sweep`` claims), its design optimisation re-run here per motor (``optimum`` claims, with
the report's design-optimisation table of the printed and the re-optimised vectors), and a
claim about the robot against the paper's model (``relative``: the profile's value less the
printed robot's, e.g. the lateral under-prediction). A default run takes about 2 minutes on
2 cores.

Verdicts: an experiment the profile was fitted to is ``met`` inside the paper's error bar
(sd, or the assumed one); a predicted claim or a model result within 15% of the paper's value
(a claim of 0, "negligible": within its sd); otherwise ``missed``.
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
import csv
from dataclasses import dataclass, replace
import math
import pathlib
import sys

import numpy as np
import yaml

from trident_common.pulse import Pulse
from trident_sim.model import simulate_jump
from trident_sim.params import ParamError, RobotParams, load_params
from trident_sim.studies.optimize import Design
from trident_sim.studies.summary import METRICS, TableFit, TableRow, table_metrics

SWEEP_METRICS = {'peak_apex_dy': 'm', 'peak_gamma_max': 'rad', 'peak_omega_c': 'rad/s'}
REOPTIMISE_EVALS = 300  # jumps per motor of the re-optimisation (optimize's default budget)
PREDICT_TOLERANCE = 0.15  # a predicted claim is met within 15% of the paper's value
DEG = math.pi / 180.0
DEFAULT_PROFILES = ('printed', 'paper_fit')


class ClaimsError(ValueError):
    """The claims file is missing or malformed (the message names the claim)."""


@dataclass(frozen=True)
class Claim:
    """One numeric claim of the paper, SI units."""

    id: str
    what: str
    metric: str
    value: float
    unit: str
    sd: float  # the paper's error bar, or the assumed one (``assumed``)
    assumed: bool
    pulse: Pulse
    # 'experiment' (on the robot), 'model' (the paper's model), 'sweep' (its parameter
    # variation), 'optimum' (its design optimisation re-run here), 'relative' (the robot
    # against the paper's model: the profile's value less the printed robot's)
    kind: str
    place: str
    role: str  # 'fit', 'predict', or 'model' (a model result, not a profile's target)
    note: str = ''
    design: dict | None = None  # a design vector: motor, L, kp, kd (drag-free, no stops)


def claims_path() -> pathlib.Path:
    """Return the installed ``paper_claims.yaml`` (ament index), else the source tree's."""
    try:
        from ament_index_python.packages import (  # noqa: I100 (optional at run time)
            PackageNotFoundError,
            get_package_share_directory,
        )
        path = pathlib.Path(get_package_share_directory('trident_sim')) / 'config' / \
            'paper_claims.yaml'
        if path.is_file():
            return path
    except (ImportError, PackageNotFoundError, ValueError, OSError):
        pass
    return pathlib.Path(__file__).resolve().parents[2] / 'config' / 'paper_claims.yaml'


def _pulse(spec: dict, cid: str) -> Pulse:
    gm, wc, we = (float(spec[k]) * DEG for k in ('gamma_max', 'omega_c', 'omega_e'))
    active = gm / abs(wc) + gm / we
    if 'rate' in spec:
        rest = 1.0 / float(spec['rate']) - active
        if rest < 0.0:
            raise ClaimsError(f'claim {cid}: rate {spec["rate"]} Hz is faster than the pulse '
                              f'({active:.3f} s)')
    else:
        rest = float(spec.get('rest', 0.3))
    return Pulse(gm, wc, we, rest)


def load_claims(path: str | pathlib.Path | None = None) -> list[Claim]:
    """Read the claims file.

    :raises ClaimsError: a missing file, a claim without a field, an unknown metric.
    """
    path = pathlib.Path(path) if path else claims_path()
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ClaimsError(f'{path}: no such claims file') from None
    except yaml.YAMLError as exc:
        raise ClaimsError(f'{path}: not YAML: {exc}') from None
    out = []
    for k, c in enumerate((data or {}).get('claims', [])):
        cid = c.get('id', f'#{k}')
        try:
            if c['metric'] not in METRICS and c['metric'] not in SWEEP_METRICS:
                raise ClaimsError(f'{path}: claim {cid}: unknown metric {c["metric"]!r}')
            sd = c.get('sd', c.get('sd_assumed'))
            out.append(Claim(cid, c['what'], c['metric'], float(c['value']), c['unit'],
                             math.nan if sd is None else float(sd),
                             'sd' not in c and 'sd_assumed' in c,
                             _pulse(c['pulse'], cid), c['kind'], c['place'], c['role'],
                             c.get('note', ''), c.get('design')))
        except KeyError as exc:
            raise ClaimsError(f'{path}: claim {cid} lacks {exc.args[0]!r}') from None
    if not out:
        raise ClaimsError(f'{path}: no claims')
    return out


def table_rows(claims: Sequence[Claim], roles: Sequence[str] = ('fit', 'predict')
               ) -> list[TableRow]:
    """Return the experimental claims as rows of a table of means (the paper_fit input).

    n = 1: the paper's error bar is taken as the standard error of its value.
    """
    return [TableRow(c.pulse, c.metric, c.value, c.sd, 1, c.role, c.place, c.id)
            for c in claims if c.kind == 'experiment' and c.role in roles]


PAPER_FIT = ('c_y', 'slip')  # the parameters robot_paper_fit.yaml carries


def fit_paper_profile(path: str | pathlib.Path, fit: Sequence[str] = PAPER_FIT,
                      claims: Sequence[Claim] | None = None) -> TableFit:
    """Fit the paper_fit profile to the experiments marked 'fit'; write its overlay to ``path``.

    calibrate's table fit (trident_sim.studies.summary) on the printed robot, each claim a
    row with n = 1 (its error bar as the standard error); the overlay is calibrate's.
    """
    from trident_sim.studies.calibrate import overlay_yaml
    from trident_sim.studies.summary import calibrate_table

    claims = list(claims if claims is not None else load_claims())
    rows = table_rows(claims, ('fit',))
    cal = calibrate_table(load_params(None), rows, fit, rtol=1e-8)
    label = ("the paper's experiments (paper, Results: "
             f'{", ".join(r.label for r in rows)}; src/trident_sim/config/paper_claims.yaml)')
    pathlib.Path(path).write_text(
        '# The paper_fit robot profile (docs/model.md#profiles). Regenerate with\n'
        '#   ros2 run trident_sim reproduce --fit-profile '
        'src/trident_description/config/robot_paper_fit.yaml\n'
        + overlay_yaml(cal, [label], '75:1'))
    return cal


def profile_params(name: str) -> RobotParams:
    """Return the parameters of a robot profile: 'printed' (the robot file) or an overlay."""
    return load_params(None if name == 'printed' else name)


def design_value(claim: Claim, base: RobotParams) -> float:
    """Return the drag-free apex rise of a design vector (the paper's model study: no stops)."""
    d = claim.design or {}
    p = replace(base.with_motor(d.get('motor', '75:1')), joint_stop='none',
                **{k: float(d[k]) for k in ('L', 'kp', 'kd') if k in d})
    return simulate_jump(p, claim.pulse, drag=False).apex_dy


def optimum(claim: Claim, base: RobotParams, max_evals: int = REOPTIMISE_EVALS
            ) -> Design:
    """Re-run the paper's design optimisation for the claim's motor from the paper's vector.

    Drag free and without stops (optimize's model study), so a profile's drag and slip do
    not enter.
    """
    from trident_sim.studies.optimize import optimize_motor

    return optimize_motor(base, (claim.design or {}).get('motor', '75:1'), 'paper',
                          max_evals=max_evals)


def relative_value(claim: Claim, params: RobotParams) -> float:
    """Return |metric| under ``params`` less under the printed robot (the paper's model)."""
    row = TableRow(claim.pulse, claim.metric, claim.value, 1.0, 1)
    mine, printed = (abs(float(v[0])) for v in table_metrics(
        [params, load_params(None)], [row], rtol=1e-8, atol=1e-11))
    return mine - printed


@dataclass
class ClaimResult:
    """A claim and this model's value under each profile."""

    claim: Claim
    values: dict[str, float]
    design: Design | None = None  # a re-optimised design vector (kind 'optimum')

    def ratio(self, profile: str) -> float:
        """Return model / paper (NaN for a claim of 0)."""
        v = self.claim.value
        return self.values[profile] / v if v else math.nan

    def verdict(self, profile: str) -> str:
        """Return 'met' or 'missed' (see the module docstring)."""
        c, v = self.claim, self.values[profile]
        if not math.isfinite(v):
            return 'missed'
        if c.role == 'fit' and profile != 'printed':
            return 'met' if abs(v - c.value) <= c.sd else 'missed'
        if c.value == 0.0:
            return 'met' if abs(v) <= c.sd else 'missed'
        return 'met' if abs(v / c.value - 1.0) <= PREDICT_TOLERANCE else 'missed'

    def how(self, profile: str) -> str:
        """Return how the profile relates to the claim: fitted, predicted, or as printed."""
        if self.claim.role == 'model':
            return 'model study'  # the paper's design study: drag-free, the same in every profile
        if profile == 'printed':
            return 'printed'
        return {'fit': 'fitted', 'predict': 'predicted'}[self.claim.role]


# The paper's parameter variation: gamma_max 15..90 deg step 5 x omega_C 70..3850 deg/s step
# 70 (880 points), with drag, at omega_E 500 deg/s (the experiments' extension rate).
SWEEP_GAMMA = tuple(range(15, 91, 5))  # [deg]
SWEEP_OMEGA = tuple(range(70, 3851, 70))  # [deg/s]
SWEEP_OMEGA_E = 500.0  # [deg/s]


@dataclass
class Variation:
    """One profile's parameter variation: the grid and its result columns (sweep.run_grid)."""

    gamma: np.ndarray  # (G,) [rad]
    omega: np.ndarray  # (W,) [rad/s]
    columns: dict[str, np.ndarray]  # each (G * W,), gamma-major

    def peak(self) -> tuple[float, float, float]:
        """Return the highest apex rise [m] and where: gamma_max [rad], omega_C [rad/s]."""
        dy = np.nan_to_num(self.columns['apex_dy_m'], nan=-np.inf)
        k = int(np.argmax(dy))
        return float(dy[k]), float(self.gamma[k // self.omega.size]), \
            float(self.omega[k % self.omega.size])


def variation(params: RobotParams, *, workers: int | None = None, cluster: str | None = None,
              gammas: Sequence[float] = SWEEP_GAMMA, omegas: Sequence[float] = SWEEP_OMEGA
              ) -> Variation:
    """Run the paper's parameter variation for ``params`` on the study engine."""
    from trident_sim.studies.sweep import run_grid

    g = np.radians(np.asarray(gammas, float))
    w = np.radians(np.asarray(omegas, float))
    cols = run_grid(params, g, w, math.radians(SWEEP_OMEGA_E), workers=workers,
                    cluster=cluster)
    return Variation(g, w, cols)


def reproduce(profiles: Sequence[str] = DEFAULT_PROFILES, claims: Sequence[Claim] | None = None,
              only: Sequence[str] | None = None, *, workers: int | None = None,
              cluster: str | None = None, variations: dict | None = None
              ) -> list[ClaimResult]:
    """Compute every claim under every profile (experiments: one table batch per profile).

    Claims of kind 'sweep' run the paper's parameter variation on the study engine
    (``workers``, ``cluster``); each profile's :class:`Variation` is put in ``variations``.

    :raises ParamError: an unknown profile. :raises ClaimsError: an unknown claim id.
    """
    claims = list(claims if claims is not None else load_claims())
    if only:
        unknown = [i for i in only if i not in {c.id for c in claims}]
        if unknown:
            raise ClaimsError(f'unknown claim {", ".join(unknown)} (known: '
                              f'{", ".join(c.id for c in claims)})')
        claims = [c for c in claims if c.id in only]
    results = [ClaimResult(c, {}) for c in claims]
    optima: dict[RobotParams, dict[str, Design]] = {}
    for name in profiles:
        params = profile_params(name)
        exp = [k for k, c in enumerate(claims) if c.kind == 'experiment']
        rows = [TableRow(claims[k].pulse, claims[k].metric, claims[k].value, 1.0, 1)
                for k in exp]
        values = table_metrics([params], rows, rtol=1e-8, atol=1e-11)[0] if rows else []
        for k, v in zip(exp, values, strict=True):
            results[k].values[name] = float(v)
        for k, c in enumerate(claims):
            if c.kind == 'model':
                results[k].values[name] = design_value(c, params)
            elif c.kind == 'relative':
                results[k].values[name] = relative_value(c, params)
            elif c.kind == 'optimum':
                # drag free: the profiles' drag and slip do not enter, so one search serves
                # every profile with the same other parameters
                key = replace(params, c_x=0.0, c_y=0.0, slip=0.0)
                if key not in optima:
                    optima[key] = {}
                if c.id not in optima[key]:
                    optima[key][c.id] = optimum(c, params)
                results[k].design = optima[key][c.id]
                results[k].values[name] = optima[key][c.id].apex_dy
        swept = [k for k, c in enumerate(claims) if c.kind == 'sweep']
        if swept:
            var = variation(params, workers=workers, cluster=cluster)
            if variations is not None:
                variations[name] = var
            peak = dict(zip(('peak_apex_dy', 'peak_gamma_max', 'peak_omega_c'), var.peak(),
                            strict=True))
            for k in swept:
                results[k].values[name] = peak[claims[k].metric]
    return results


def _fmt(value: float, unit: str) -> str:
    if not math.isfinite(value):
        return str(value)
    if unit == 'm':
        return f'{value * 1e3:.1f} mm'
    if unit == 'm/s':
        return f'{value * 1e2:.2f} cm/s'
    if unit == 'rad':
        return f'{math.degrees(value):.0f} deg'
    if unit == 'rad/s':
        return f'{math.degrees(value):.0f} deg/s'
    return f'{value:.3g}'


def write_csv(path: pathlib.Path, results: Sequence[ClaimResult], profiles: Sequence[str]
              ) -> None:
    """Write claims.csv: one row per claim, SI units, each profile's value, ratio, verdict."""
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['id', 'what', 'metric', 'unit', 'paper', 'paper_sd', 'sd_assumed', 'kind',
                    'place'] + [f'{p}_{col}' for p in profiles
                                for col in ('value', 'ratio', 'verdict', 'role')])
        for r in results:
            c = r.claim
            w.writerow([c.id, c.what, c.metric, c.unit, repr(c.value), repr(c.sd), c.assumed,
                        c.kind, c.place] + [x for p in profiles for x in (
                            f'{r.values[p]:.6g}', f'{r.ratio(p):.4g}', r.verdict(p), r.how(p))])


def read_csv(path: str | pathlib.Path) -> list[dict[str, str]]:
    """Read a claims.csv back (the reproduction test compares a fresh run with it)."""
    with open(path, newline='') as f:
        return list(csv.DictReader(f))


def plot_ratios(path: pathlib.Path, results: Sequence[ClaimResult], profiles: Sequence[str]
                ) -> None:
    """Draw model / paper per claim and profile, with the 15% band and the error bars."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    shown = [r for r in results if r.claim.value]
    fig, ax = plt.subplots(figsize=(9, 0.45 * len(shown) + 1.5))
    for j, p in enumerate(profiles):
        ys = [k + 0.3 * (j - (len(profiles) - 1) / 2) for k in range(len(shown))]
        ax.barh(ys, [r.ratio(p) for r in shown], height=0.28, label=p)
    for k, r in enumerate(shown):
        band = r.claim.sd / abs(r.claim.value)
        ax.plot([1 - band, 1 + band], [k, k], '|-', color='0.3', lw=1)
    ax.axvspan(1 - PREDICT_TOLERANCE, 1 + PREDICT_TOLERANCE, color='0.9', zorder=0)
    ax.axvline(1.0, color='k', lw=0.8)
    ax.set_yticks(range(len(shown)), [r.claim.id for r in shown], fontsize=8)
    ax.set_xlabel("model / paper (grey band: 15 %; bars: the paper's error bar)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_variation(path: pathlib.Path, var: Variation, profile: str) -> None:
    """Contours of apex rise, lateral displacement, efficiency, vertical-to-lateral ratio."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    c = var.columns
    dx = c['apex_dx_m']
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(dx != 0.0, c['apex_dy_m'] / np.abs(dx), np.nan)
    panels = [('apex rise [mm]', c['apex_dy_m'] * 1e3), ('lateral [mm]', dx * 1e3),
              ('efficiency [%]', c['efficiency'] * 1e2), ('vertical / lateral [-]', ratio)]
    gw, gg = np.meshgrid(np.degrees(var.omega), np.degrees(var.gamma))
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True, sharey=True)
    for ax, (label, values) in zip(axes.ravel(), panels, strict=True):
        z = np.asarray(values, float).reshape(gg.shape)
        cs = ax.contourf(gw, gg, np.ma.masked_invalid(z), levels=14, cmap='viridis')
        fig.colorbar(cs, ax=ax)
        ax.plot(gw.ravel(), gg.ravel(), '.', ms=1.5, color='0.6')
        ax.set_title(f'{label}, {profile}', fontsize=9)
    peak, pg, pw = var.peak()
    axes[0, 0].plot(math.degrees(pw), math.degrees(pg), 'r*', ms=10)
    for ax in axes[1]:
        ax.set_xlabel('omega_C [deg/s]')
    for ax in axes[:, 0]:
        ax.set_ylabel('gamma_max [deg]')
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_shape(path: pathlib.Path, profiles: Sequence[str]) -> None:
    """Draw the joint angles of the peak jump (90 deg, 1000/500 deg/s) under each profile."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    pulse = Pulse(90 * DEG, 1000 * DEG, 500 * DEG, 0.0)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name in profiles:
        run = simulate_jump(profile_params(name), pulse)
        g = np.degrees(run.series.gamma)
        for j, style in ((0, '-'), (1, '--')):
            ax.plot(run.series.t * 1e3, g[:, j], style, label=f'gamma{j + 1}, {name}')
    ax.set_xlabel('time from pulse start [ms]')
    ax.set_ylabel('joint angle [deg]')
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def format_report(results: Sequence[ClaimResult], profiles: Sequence[str], command: str,
                  figures: Sequence[str] = ()) -> str:
    """Return report.md: the claims table, with each value's place in the paper."""
    head = ['claim', 'paper'] + [f'{p}' for p in profiles] + ['place in the paper']
    lines = ['# The paper reproduced', '',
             f"Generated by `{command}` (trident_sim.studies.reproduce); the paper's values",
             "are in `src/trident_sim/config/paper_claims.yaml`. Each profile's cell: its value,",
             "the ratio to the paper's, the verdict, and whether the profile was fitted to the",
             'claim or predicts it (docs/model.md#profiles). Experiments are met inside the',
             'paper\'s error bar when fitted, within 15% when predicted; "sd assumed" marks an',
             'error bar the paper does not print.', '',
             '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for r in results:
        c = r.claim
        paper = f'{_fmt(c.value, c.unit)} ± {_fmt(c.sd, c.unit)}' + (
            ' (sd assumed)' if c.assumed else '') if math.isfinite(c.sd) else \
            _fmt(c.value, c.unit)
        cells = [f'{c.id}: {c.what}', paper]
        for p in profiles:
            ratio = r.ratio(p)
            cells.append(f'{_fmt(r.values[p], c.unit)}'
                         + (f' ({ratio:.2f}x)' if math.isfinite(ratio) else '')
                         + f', {r.verdict(p)}, {r.how(p)}')
        cells.append(c.place + (f'; {c.note}' if c.note else ''))
        lines.append('| ' + ' | '.join(cells) + ' |')
    lines += optimisation_table(results)
    lines += ['', *(f'![{f}]({f})' for f in figures)]
    return '\n'.join(lines) + '\n'


def _vector(x: Sequence[float]) -> str:
    L, gm, wc, we, kp, kd = x
    return (f'{L * 1e3:.0f} mm, {math.degrees(gm):.0f}°, {math.degrees(wc):.0f}/'
            f'{math.degrees(we):.0f} °/s, {kp:.2g}, {kd:.2g}')


def optimisation_table(results: Sequence[ClaimResult]) -> list[str]:
    """Return the report's design-optimisation table: per motor, printed and re-optimised."""
    from trident_sim.studies.optimize import PAPER

    printed = {r.claim.design.get('motor'): r for r in results
               if r.claim.kind == 'model' and r.claim.design}
    again = {r.design.motor: r for r in results if r.design is not None}
    motors = [m for m in PAPER if m in printed or m in again]
    if not motors:
        return []
    lines = ['', '## Design optimisation, per motor', '',
             "Drag free, no joint stops (the paper's model study, the same under every "
             "profile). The vectors: L, γ_max, ω_C/ω_E, K_p, K_d. Re-optimised: `optimize`'s "
             f"Nelder-Mead from the paper's vector, {REOPTIMISE_EVALS} jumps per motor "
             '(whether the simplex converged in that budget is said).', '',
             "| motor | the paper's vector | the paper's apex rise | this model, the paper's "
             'vector | re-optimised vector | this model, re-optimised |',
             '|---|---|---|---|---|---|']
    for m in motors:
        r = printed.get(m) or again[m]
        value = next(iter(printed[m].values.values())) if m in printed else math.nan
        d = again[m].design if m in again else None
        lines.append(f'| {m} | {_vector(PAPER[m])} | {_fmt(r.claim.value, "m")} | '
                     f'{_fmt(value, "m")} | '
                     + (f'{_vector(d.x)} | {_fmt(d.apex_dy, "m")}'
                        + ('' if d.converged else ' (budget spent, not converged)')
                        if d else '- | -') + ' |')
    return lines


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='reproduce', description=__doc__.split('\n')[0])
    p.add_argument('--out', default='reproduction', help='output directory')
    p.add_argument('--profiles', default=','.join(DEFAULT_PROFILES),
                   help='comma-separated robot profiles (printed: the robot file; NAME: the '
                   'overlay robot_NAME.yaml of trident_description)')
    p.add_argument('--only', default=None, help='comma-separated claim ids (default: all)')
    p.add_argument('--claims', default=None, help='claims YAML (default: the packaged one)')
    p.add_argument('--no-plots', action='store_true')
    p.add_argument('--workers', type=int, default=None,
                   help='local worker processes of the parameter variation (default: cores)')
    p.add_argument('--cluster', default=None,
                   help='run the parameter variation on a Dask cluster (tcp://HOST:8786)')
    p.add_argument('--fit-profile', default=None, metavar='FILE',
                   help='instead: fit the paper_fit profile to the claims marked fit and '
                   'write its overlay to FILE (trident_description/config/robot_paper_fit.yaml)')
    return p


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point: 0 done, 1 bad input."""
    args = build_parser().parse_args(argv)
    if args.fit_profile:
        from trident_sim.studies.calibrate import format_table_report
        from trident_sim.studies.identify import FitError

        try:
            cal = fit_paper_profile(args.fit_profile, claims=load_claims(args.claims))
        except (ParamError, ClaimsError, FitError) as err:
            print(f'reproduce: {err}', file=sys.stderr)
            return 1
        print(format_table_report(cal, 'paper_claims.yaml (role fit)'), end='')
        print(f'wrote {args.fit_profile}')
        return 0
    profiles = [p.strip() for p in args.profiles.split(',') if p.strip()]
    only = [c.strip() for c in args.only.split(',')] if args.only else None
    variations: dict = {}
    try:
        results = reproduce(profiles, load_claims(args.claims), only, workers=args.workers,
                            cluster=args.cluster, variations=variations)
    except (ParamError, ClaimsError) as err:
        print(f'reproduce: {err}', file=sys.stderr)
        return 1
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / 'claims.csv', results, profiles)
    figures = []
    if not args.no_plots:
        plot_ratios(out / 'claims.png', results, profiles)
        figures.append('claims.png')
        for name, var in variations.items():
            plot_variation(out / f'variation_{name}.png', var, name)
            figures.append(f'variation_{name}.png')
        if only is None:
            plot_shape(out / 'shape.png', profiles)
            figures.append('shape.png')
    command = 'ros2 run trident_sim reproduce --out DIR' + (
        f' --profiles {args.profiles}' if args.profiles != ','.join(DEFAULT_PROFILES) else '') \
        + (f' --only {args.only}' if args.only else '')
    report = format_report(results, profiles, command, figures)
    (out / 'report.md').write_text(report)
    print(report, end='')
    return 0


if __name__ == '__main__':
    sys.exit(main())
