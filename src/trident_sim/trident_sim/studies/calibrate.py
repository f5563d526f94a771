"""``ros2 run trident_sim calibrate``: fit the model to jumps recorded by this stack.

    ros2 run trident_sim calibrate BAG... [--fit c_y,slip,stall_scale] [--out DIR]
                                          [--params FILE] [--motor 75:1]

Reads the jumps of each rosbag2 bag (/trident/gait_pulse, /joint_states,
/trident/mocap/markers, and /trident/pulse_status when present), fits the named parameters
(:data:`trident_sim.studies.identify.FIT_PARAMETERS`) with least squares and writes to DIR:
``report.txt`` (estimates, 95% intervals, correlation, warnings, residuals per jump),
``residuals.csv``, ``overlay.png`` (measured against simulated joint traces, before and after)
and ``calibrated_robot.yaml``, an overlay of the fitted values only that ``--params`` of the
studies and ``params_file`` of sim_node accept. docs/calibration.md.

Exit status: 0 done, 1 bad input (missing topic or file, too few jumps, bad parameter),
3 the fit failed (NaN, failed simulation, no convergence). Nothing is written unless the fit
succeeded; ``calibrated_robot.yaml`` is written last.
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
import csv
import datetime
import math
import pathlib
import sys

import numpy as np
import yaml

from trident_common.robot import SCHEMA
from trident_sim.params import MOTOR_PRESETS, ParamError, RobotParams, load_params
from trident_sim.studies.identify import (
    DEFAULT_FIT,
    FIT_PARAMETERS,
    Calibration,
    FitError,
    Noise,
    calibrate,
)
from trident_sim.studies.recordings import MeasuredJump, Recording, RecordingError, read_inputs

OVERLAY_NAME = 'calibrated_robot.yaml'
PLOT_JUMPS = 6  # jumps drawn in the overlay plot


def format_report(cal: Calibration, rec: Recording) -> str:
    """Return the text report of a calibration."""
    lines = [f'calibration from {", ".join(rec.inputs)}',
             f'{len(rec.jumps)} jumps used, {len(rec.skipped)} skipped',
             *(f'  skipped: {s}' for s in rec.skipped),
             f'{cal.n_residuals} residuals, {cal.evaluations} model evaluations, '
             f'{cal.elapsed:.1f} s',
             f'cost {cal.cost_before:.6g} -> {cal.cost_after:.6g} '
             f'(reduced chi-square {cal.reduced_chi2:.3f})', '',
             f'{"parameter":<16}{"start":>12}{"estimate":>12}{"95% CI low":>13}'
             f'{"95% CI high":>13}  unit']
    for k, name in enumerate(cal.names):
        lo, hi = cal.ci95[k]
        lines.append(f'{name:<16}{cal.initial[k]:>12.6g}{cal.estimate[k]:>12.6g}{lo:>13.6g}'
                     f'{hi:>13.6g}  {cal.units[k]}'
                     + ('   NOT IDENTIFIABLE' if name in cal.not_identifiable else ''))
    lines += ['', 'correlation:', ' ' * 16 + ''.join(f'{n:>14}' for n in cal.names)]
    for k, name in enumerate(cal.names):
        lines.append(f'{name:<16}' + ''.join(f'{v:>14.3f}' for v in cal.correlation[k]))
    lines += ['', *(f'WARNING: {w}' for w in cal.warnings)] if cal.warnings else []
    lines += ['', 'residuals per jump (simulated - measured), before -> after:',
              f'{"jump":<40}{"joint rms [deg]":>18}{"apex dy [mm]":>18}{"net dx [mm]":>18}'
              f'{"net dy [mm]":>18}']
    for b, a in zip(cal.before, cal.after, strict=True):
        lines.append(f'{a.source[-40:]:<40}'
                     f'{math.degrees(b.joint_rms):>8.3f} ->{math.degrees(a.joint_rms):>7.3f}'
                     + ''.join(f'{getattr(b, f) * 1e3:>8.2f} ->{getattr(a, f) * 1e3:>7.2f}'
                               for f in ('apex_dy', 'net_dx', 'net_dy')))
    return '\n'.join(lines) + '\n'


# RobotParams field -> dotted path of the robot file ('{motor}': the preset that was fitted)
ROBOT_FILE_PATHS = {
    'c_x': 'drag.lateral', 'c_y': 'drag.vertical', 'slip': 'contact.slip',
    'k_isf': 'link.inertia_scale', 'kp': 'control.kp', 'kd': 'control.kd',
    'stop_stiffness': 'joint.stop.stiffness',
    'tau_stall': 'motor.presets.{motor}.stall_torque',
    'omega_nl': 'motor.presets.{motor}.no_load_speed',
}


def overlay_yaml(cal: Calibration, inputs: Sequence[str], motor: str) -> str:
    """Return the robot-file overlay with only the fitted values, each with its source.

    It has the robot file's form (``{value, unit, source}`` leaves, trident_common.robot), so
    ``load_robot``, ``load_params``, the studies' ``--params`` and sim_node accept it.
    """
    today = datetime.date.today().isoformat()
    source = f'calibrated from {", ".join(inputs)} on {today}'
    ci = dict(zip(cal.names, cal.ci95, strict=True))
    tree: dict = {}
    for name in cal.names:
        if name in cal.not_identifiable:
            continue  # the data do not determine it: the robot file keeps its value
        spec = FIT_PARAMETERS[name]
        path = ROBOT_FILE_PATHS[spec.field].format(motor=motor).split('.')
        unit = SCHEMA[ROBOT_FILE_PATHS[spec.field].replace('{motor}', '*')][0]
        lo, hi = ci[name]
        node = tree
        for part in path[:-1]:
            node = node.setdefault(part, {})
        node[path[-1]] = {'value': float(getattr(cal.params, spec.field)), 'unit': unit,
                          'source': f'{source}; {name} 95% CI {lo:.6g} .. {hi:.6g}'}
    lines = [f'# Robot-file overlay: {source} (ros2 run trident_sim calibrate).',
             '# Only the fitted values; everything else comes from the packaged robot file.',
             *(f'# {n}: not identifiable from these jumps, left out' for n in
               cal.not_identifiable)]
    return '\n'.join(lines) + '\n' + (yaml.safe_dump(tree, sort_keys=False) if tree else '{}\n')


def write_residuals(path: pathlib.Path, cal: Calibration) -> None:
    """Write one row per jump: before and after residuals, SI units."""
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['jump', 'joint_rms_before_rad', 'joint_rms_after_rad', 'apex_dy_before_m',
                    'apex_dy_after_m', 'net_dx_before_m', 'net_dx_after_m', 'net_dy_before_m',
                    'net_dy_after_m'])
        for b, a in zip(cal.before, cal.after, strict=True):
            w.writerow([a.source, *(repr(v) for pair in (
                (b.joint_rms, a.joint_rms), (b.apex_dy, a.apex_dy), (b.net_dx, a.net_dx),
                (b.net_dy, a.net_dy)) for v in pair)])


def plot_overlay(path: pathlib.Path, cal: Calibration, jumps: Sequence[MeasuredJump]) -> None:
    """Draw measured and simulated joint traces (before/after) of the first jumps."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    shown = min(PLOT_JUMPS, len(jumps))
    fig, axes = plt.subplots(shown, 2, figsize=(10, 2.2 * shown), squeeze=False, sharex='row')
    for k in range(shown):
        j = jumps[k]
        for col in range(2):
            ax = axes[k, col]
            ax.plot(j.t * 1e3, np.degrees(j.gamma[:, col]), '.', ms=3, color='0.3',
                    label='measured')
            ax.plot(j.t * 1e3, np.degrees(cal.simulated_before.gamma[k][:, col]), '--',
                    color='tab:orange', label='model before')
            ax.plot(j.t * 1e3, np.degrees(cal.simulated_after.gamma[k][:, col]), '-',
                    color='tab:blue', label='model after')
            ax.set_ylabel(f'gamma{col + 1} [deg]')
            ax.set_title(f'{j.source[-40:]}', fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel('time from pulse start [ms]')
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='calibrate', description=__doc__.split('\n')[0])
    p.add_argument('inputs', nargs='+', metavar='INPUT', help='rosbag2 bag directories')
    p.add_argument('--fit', default=','.join(DEFAULT_FIT),
                   help=f'comma-separated parameters to fit (default {",".join(DEFAULT_FIT)}; '
                   f'choose from {", ".join(FIT_PARAMETERS)})')
    p.add_argument('--out', default='calibration_out', help='output directory')
    p.add_argument('--params', default=None,
                   help='robot YAML to start from (default: the packaged robot file)')
    p.add_argument('--motor', default='75:1', choices=sorted(MOTOR_PRESETS))
    p.add_argument('--joint-noise-deg', type=float, default=math.degrees(Noise().joint),
                   help='joint-angle measurement noise, std [deg] (default 0.14)')
    p.add_argument('--head-noise-mm', type=float, default=Noise().head * 1e3,
                   help='head displacement noise, std [mm] (default 0.5)')
    p.add_argument('--rtol', type=float, default=1e-6, help='integration tolerance')
    p.add_argument('--max-evaluations', type=int, default=200)
    return p


def run(args: argparse.Namespace) -> tuple[Calibration, Recording, RobotParams]:
    """Read the inputs and fit; the library path of :func:`main`.

    :raises RecordingError, ParamError, FitError: as :func:`main` reports them.
    """
    base = load_params(args.params, args.motor)
    noise = Noise(math.radians(args.joint_noise_deg), args.head_noise_mm * 1e-3)
    fit = [n.strip() for n in args.fit.split(',') if n.strip()]
    rec = read_inputs(args.inputs, base)
    rec.require()
    cal = calibrate(base, rec.jumps, fit, noise=noise, rtol=args.rtol,
                    max_evaluations=args.max_evaluations)
    return cal, rec, base


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    args = build_parser().parse_args(argv)
    try:
        cal, rec, _ = run(args)
    except (RecordingError, ParamError) as err:
        print(f'calibrate: {err}', file=sys.stderr)
        return 1
    except FitError as err:
        print(f'calibrate: fit failed, nothing written: {err}', file=sys.stderr)
        return 3
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = format_report(cal, rec)
    (out / 'report.txt').write_text(report)
    write_residuals(out / 'residuals.csv', cal)
    plot_overlay(out / 'overlay.png', cal, rec.jumps)
    (out / OVERLAY_NAME).write_text(overlay_yaml(cal, rec.inputs, args.motor))
    print(report, end='')
    print(f'wrote {out / OVERLAY_NAME}: use it as --params of the studies, or start sim_node '
          f'with -p params_file:={out / OVERLAY_NAME}' + ''.join(
              f' -p {n}:={getattr(cal.params, n)!r}' for n in ('kp', 'kd', 'slip')
              if n in cal.names) + ' (its kp, kd and slip parameters override the file)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
