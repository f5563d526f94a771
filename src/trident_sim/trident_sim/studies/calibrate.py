"""``ros2 run trident_sim calibrate``: fit the model to jumps recorded by this stack.

    ros2 run trident_sim calibrate INPUT... [--fit c_y,slip,stall_scale] [--out DIR]
                                            [--params FILE] [--motor 75:1]
                                            [--pulses LOG]... [--angle-channels A1 A2]
                                            [--current-channels I1 I2]
    ros2 run trident_sim calibrate --table MEANS.csv [--fit ...] [--out DIR] [--params FILE]

Reads the jumps of each input: a rosbag2 bag (/trident/gait_pulse, /joint_states,
/trident/mocap/markers, and /trident/pulse_status and /trident/motor_state when present), or
a Vicon Nexus CSV capture with its pulse log (``--pulses``, one per capture, in order; joint
angles and motor currents from its Devices channels when named). Fits the named parameters
(:data:`trident_sim.studies.identify.FIT_PARAMETERS`) with least squares and writes to DIR:
``report.txt`` (estimates, 95% intervals, correlation, warnings, residuals per jump),
``residuals.csv``, ``overlay.png`` (measured against simulated joint traces, before and after)
and ``calibrated_robot.yaml``, an overlay of the fitted values only that ``--params`` of the
studies and ``params_file`` of sim_node accept. With ``--table`` the input is instead a table
of per-operating-point means +- sd with n (a paper's or a lab notebook's,
trident_sim.studies.summary); the report then lists every row before and after, and
``rows.csv`` replaces ``residuals.csv``. docs/calibration.md.

Exit status: 0 done, 1 bad input (missing topic, file, pulse log or head markers, pulse
times outside the capture, too few jumps, bad parameter),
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

import yaml

from trident_common.robot import SCHEMA
from trident_sim.params import MOTOR_PRESETS, ParamError, load_params
from trident_sim.studies.identify import (
    DEFAULT_FIT,
    FIT_PARAMETERS,
    Calibration,
    FitError,
    Noise,
    calibrate,
    current_noise,
    without_currents,
)
from trident_sim.studies.recordings import (
    STILL_ACTIONS,
    STILL_HEAD,
    STILL_JOINT,
    MeasuredJump,
    NexusChannels,
    Recording,
    RecordingError,
    Stillness,
    read_inputs,
)
from trident_sim.studies.summary import METRICS, TableFit, calibrate_table, read_table

OVERLAY_NAME = 'calibrated_robot.yaml'
PLOT_JUMPS = 6  # jumps drawn in the overlay plot
MIN_CURRENT_NOISE = 0.001  # [A] floor of the estimated current noise (a quantised sensor)


def format_report(cal: Calibration, rec: Recording, notes: Sequence[str] = ()) -> str:
    """Return the text report of a calibration (``notes``: e.g. where the weights came from)."""
    lines = [f'calibration from {", ".join(rec.inputs)}',
             f'{len(rec.jumps)} jumps used, {len(rec.skipped)} skipped',
             *(f'  skipped: {s}' for s in rec.skipped),
             f'{rec.not_still} jumps not still before their pulse (stillness check: '
             f'{len(rec.flagged)} flagged and kept, the rest skipped)',
             *(f'  flagged: {s}' for s in rec.flagged), *notes,
             f'{cal.n_residuals} residuals, {cal.evaluations} batched evaluations (each the '
             f'estimate and its Jacobian steps), {cal.elapsed:.1f} s',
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
              f'{"jump":<40}{"joint rms [deg]":>18}{"current rms [mA]":>18}{"apex dy [mm]":>18}'
              f'{"net dx [mm]":>18}{"net dy [mm]":>18}']
    for b, a in zip(cal.before, cal.after, strict=True):
        lines.append(f'{a.source[-40:]:<40}'
                     f'{math.degrees(b.joint_rms):>8.3f} ->{math.degrees(a.joint_rms):>7.3f}'
                     f'{b.current_rms * 1e3:>8.1f} ->{a.current_rms * 1e3:>7.1f}'
                     + ''.join(f'{getattr(b, f) * 1e3:>8.2f} ->{getattr(a, f) * 1e3:>7.2f}'
                               for f in ('apex_dy', 'net_dx', 'net_dy')))
    return '\n'.join(lines) + '\n'


def format_table_report(cal: TableFit, table: str) -> str:
    """Return the text report of a table fit: estimates, correlation, warnings, every row."""
    lines = [f'calibration from the table {table}',
             f'{sum(r.role == "fit" for r in cal.rows)} rows fitted, '
             f'{sum(r.role == "predict" for r in cal.rows)} predicted (held out); each '
             'residual (model - mean) / (sd / sqrt(n))',
             f'{cal.evaluations} batched evaluations, {cal.elapsed:.1f} s',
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
    lines += ['', 'rows (SI units), model before -> after:',
              f'{"row":<58}{"role":>8}{"mean":>11}{"sd":>10}{"n":>4}{"before":>11}'
              f'{"after":>11}{"z after":>9}']
    for r, b, a in zip(cal.rows, cal.before, cal.after, strict=True):
        lines.append(f'{r.describe()[:58]:<58}{r.role:>8}{r.mean:>11.4g}{r.sd:>10.3g}'
                     f'{r.n:>4}{b:>11.4g}{a:>11.4g}{(a - r.mean) / r.se:>+9.1f}')
    return '\n'.join(lines) + '\n'


def write_rows(path: pathlib.Path, cal: TableFit) -> None:
    """Write one line per table row: the mean, sd, n and the model before and after, SI."""
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['row', 'metric', 'unit', 'role', 'mean', 'sd', 'n', 'model_before',
                    'model_after', 'source'])
        for r, b, a in zip(cal.rows, cal.before, cal.after, strict=True):
            w.writerow([r.describe(), r.metric, METRICS[r.metric][0], r.role, repr(r.mean),
                        repr(r.sd), r.n, repr(float(b)), repr(float(a)), r.source])


# RobotParams field -> dotted path of the robot file ('{motor}': the preset that was fitted)
ROBOT_FILE_PATHS = {
    'c_x': 'drag.lateral', 'c_y': 'drag.vertical', 'slip': 'contact.slip',
    'k_isf': 'link.inertia_scale', 'kp': 'control.kp', 'kd': 'control.kd',
    'stop_stiffness': 'joint.stop.stiffness',
    'tau_stall': 'motor.presets.{motor}.stall_torque',
    'omega_nl': 'motor.presets.{motor}.no_load_speed',
}


def overlay_yaml(cal: Calibration | TableFit, inputs: Sequence[str], motor: str) -> str:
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
        w.writerow(['jump', 'joint_rms_before_rad', 'joint_rms_after_rad',
                    'current_rms_before_A', 'current_rms_after_A', 'apex_dy_before_m',
                    'apex_dy_after_m', 'net_dx_before_m', 'net_dx_after_m', 'net_dy_before_m',
                    'net_dy_after_m'])
        for b, a in zip(cal.before, cal.after, strict=True):
            w.writerow([a.source, *(repr(v) for pair in (
                (b.joint_rms, a.joint_rms), (b.current_rms, a.current_rms),
                (b.apex_dy, a.apex_dy), (b.net_dx, a.net_dx), (b.net_dy, a.net_dy))
                for v in pair)])


def plot_overlay(path: pathlib.Path, cal: Calibration, jumps: Sequence[MeasuredJump]) -> None:
    """Draw measured and simulated joint traces and currents (before/after) of the first jumps.

    Jumps without joint traces (a Nexus capture without angle channels) show the currents
    only, or nothing; the head displacements are in the report.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    shown = min(PLOT_JUMPS, len(jumps))
    with_current = any(j.t_current.size for j in jumps)
    ncols = 4 if with_current else 2
    fig, axes = plt.subplots(shown, ncols, figsize=(5 * ncols, 2.2 * shown), squeeze=False,
                             sharex='row')
    for k in range(shown):
        j = jumps[k]
        for col in range(ncols):
            ax = axes[k, col]
            if col < 2:
                t, meas, scale, label = j.t, j.gamma, math.degrees(1.0), f'gamma{col + 1} [deg]'
                before, after = cal.simulated_before.gamma[k], cal.simulated_after.gamma[k]
            else:
                t, meas, scale, label = j.t_current, j.current, 1e3, f'I{col - 1} [mA]'
                before, after = cal.simulated_before.current[k], cal.simulated_after.current[k]
            c = col % 2
            ax.plot(t * 1e3, meas[:, c] * scale, '.', ms=3, color='0.3', label='measured')
            ax.plot(t * 1e3, before[:, c] * scale, '--', color='tab:orange',
                    label='model before')
            ax.plot(t * 1e3, after[:, c] * scale, '-', color='tab:blue', label='model after')
            ax.set_ylabel(label)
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
    p.add_argument('inputs', nargs='*', metavar='INPUT',
                   help='rosbag2 bag directories, or Vicon Nexus CSV captures (*.csv, each with '
                   'a --pulses log)')
    p.add_argument('--table', default=None, metavar='MEANS',
                   help='instead of recordings: a CSV table of per-operating-point means +- sd '
                   'with n (docs/calibration.md#tables-of-means)')
    p.add_argument('--pulses', action='append', default=[], metavar='LOG',
                   help='pulse log (CSV) of a Nexus capture; once per capture, in the order '
                   'of the captures (docs/calibration.md#pulse-log)')
    p.add_argument('--pulse-time-offset', type=float, default=0.0, metavar='SECONDS',
                   help="added to the pulse logs' starts to put them in capture time")
    p.add_argument('--angle-channels', nargs=2, metavar=('NAME', 'NAME'), default=None,
                   help='Nexus Devices channels of the joint 1, 2 angles (encoder outputs)')
    p.add_argument('--angle-scale', type=float, default=1.0,
                   help='[rad/V] for angle channels in V (channels in rad or deg: unused)')
    p.add_argument('--current-channels', nargs=2, metavar=('NAME', 'NAME'), default=None,
                   help='Nexus Devices channels of the joint 1, 2 motor currents')
    p.add_argument('--current-scale', type=float, default=1.0,
                   help='[A/V] current sensor gain for channels in V (channels in A: unused)')
    p.add_argument('--no-current', action='store_true',
                   help='fit the kinematics only: ignore /trident/motor_state and current '
                   'channels')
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
    p.add_argument('--current-noise-ma', type=float, default=None,
                   help='motor current noise, std [mA] (default: estimated from the scatter '
                   'at rest before the pulses)')
    p.add_argument('--still-head-mm', type=float, default=STILL_HEAD * 1e3,
                   help='head travel [mm] over the 0.1 s before a pulse above which the robot '
                   'is not still (default %(default).1f)')
    p.add_argument('--still-joint-deg', type=float, default=math.degrees(STILL_JOINT),
                   help='joint travel [deg] over the 0.1 s before a pulse above which the '
                   'robot is not still (default %(default).2f)')
    p.add_argument('--not-still', choices=STILL_ACTIONS, default='skip',
                   help='a jump whose robot was not still before the pulse: skip it (default) '
                   'or keep it flagged in the report')
    p.add_argument('--rtol', type=float, default=1e-6, help='integration tolerance')
    p.add_argument('--max-evaluations', type=int, default=200)
    p.add_argument('--no-plots', action='store_true', help='do not draw overlay.png')
    return p


def _pair(names: Sequence[str] | None) -> tuple[str, str] | None:
    return None if names is None else (names[0], names[1])


def run(args: argparse.Namespace) -> tuple[Calibration, Recording, list[str]]:
    """Read the inputs and fit; the library path of :func:`main`.

    :return: the calibration, the recording and notes for the report.
    :raises RecordingError, ParamError, FitError: as :func:`main` reports them.
    """
    base = load_params(args.params, args.motor)
    fit = [n.strip() for n in args.fit.split(',') if n.strip()]
    channels = NexusChannels(_pair(args.angle_channels), args.angle_scale,
                             _pair(args.current_channels), args.current_scale)
    still = Stillness(args.still_head_mm * 1e-3, math.radians(args.still_joint_deg),
                      args.not_still)
    rec = read_inputs(args.inputs, base, pulse_logs=args.pulses, channels=channels,
                      pulse_time_offset=args.pulse_time_offset, currents=not args.no_current,
                      still=still)
    rec.require()
    jumps = without_currents(rec.jumps) if args.no_current else rec.jumps
    notes = []
    n_current = sum(j.t_current.size > 0 for j in jumps)
    if args.current_noise_ma is not None:
        i_noise = args.current_noise_ma * 1e-3
        source = 'given'
    else:
        estimate = current_noise(jumps)
        i_noise = max(estimate or Noise().current, MIN_CURRENT_NOISE)
        source = 'default (no currents at rest)' if estimate is None else \
            'estimated from the scatter at rest before the pulses'
    if n_current:
        notes.append(f'motor currents of {n_current} jumps used, noise {i_noise * 1e3:.1f} mA '
                     f'({source})')
    else:
        notes.append('no motor currents: kinematics only')
    noise = Noise(math.radians(args.joint_noise_deg), args.head_noise_mm * 1e-3, i_noise)
    cal = calibrate(base, jumps, fit, noise=noise, rtol=args.rtol,
                    max_evaluations=args.max_evaluations)
    return cal, rec, notes


def run_table(args: argparse.Namespace) -> TableFit:
    """Read a table of means and fit it; the library path of ``main --table``.

    :raises RecordingError, ParamError, FitError: as :func:`main` reports them.
    """
    if args.inputs:
        raise RecordingError('give either recordings (INPUT...) or --table, not both')
    base = load_params(args.params, args.motor)
    fit = [n.strip() for n in args.fit.split(',') if n.strip()]
    return calibrate_table(base, read_table(args.table), fit, rtol=args.rtol,
                           max_evaluations=args.max_evaluations)


def main_table(args: argparse.Namespace) -> int:
    """``calibrate --table``: fit, write report.txt, rows.csv and the overlay."""
    try:
        cal = run_table(args)
    except (RecordingError, ParamError) as err:
        print(f'calibrate: {err}', file=sys.stderr)
        return 1
    except FitError as err:
        print(f'calibrate: fit failed, nothing written: {err}', file=sys.stderr)
        return 3
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = format_table_report(cal, args.table)
    (out / 'report.txt').write_text(report)
    write_rows(out / 'rows.csv', cal)
    (out / OVERLAY_NAME).write_text(overlay_yaml(cal, [args.table], args.motor))
    print(report, end='')
    print(f'wrote {out / OVERLAY_NAME}')
    return 0


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    args = build_parser().parse_args(argv)
    if args.table is not None:
        return main_table(args)
    if not args.inputs:
        print('calibrate: give recordings (INPUT...) or --table MEANS.csv', file=sys.stderr)
        return 1
    try:
        cal, rec, notes = run(args)
    except (RecordingError, ParamError) as err:
        print(f'calibrate: {err}', file=sys.stderr)
        return 1
    except FitError as err:
        print(f'calibrate: fit failed, nothing written: {err}', file=sys.stderr)
        return 3
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = format_report(cal, rec, notes)
    (out / 'report.txt').write_text(report)
    write_residuals(out / 'residuals.csv', cal)
    if not args.no_plots:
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
