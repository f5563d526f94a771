"""Benchmark of ``calibrate``: the Jacobian in one batch vs one batch per point vs ``solve_ivp``.

The same fit (C_y, slip and the stall-torque scale from 30 recorded jumps: the model with
C_y x1.5, slip 7 mm and stall torque x0.85, plus encoder and marker noise) is run three times:

* batched: :func:`trident_sim.studies.identify.calibrate` as shipped, every evaluation (the
  estimate and one finite-difference step per parameter, 4 x 30 jumps) one
  :class:`~trident_sim.integrator.BatchIntegrator` run;
* one batch per point: the same, with each of those 4 parameter sets a batch of its own
  (30 jumps), as before the per-point parameters (trident_sim.point_params);
* solve_ivp per jump: the same calibrate with its simulation swapped for a loop over the
  jumps, each a plain scipy ``solve_ivp`` (RK45, same rtol/atol, same right-hand side of one
  point) with terminal events for lift-off and apex, the plastic landing and slip between runs,
  to the end of the rest as the batched run. (The batched run steps the rest with its
  Rosenbrock pair, ``stiff_rest``; RK45 through the stiff rest is most of this way's cost.)

Each is repeated (``--repeats``, interleaved: the machine is shared); medians and their ratios
are printed, with the estimates of each (they must agree within their intervals).

Oracle (benchcheck.py): the batched fit's 95% intervals cover the truth the recording was
made with; the estimates of the per-point batches and of solve_ivp lie within the batched
fit's 95% intervals of its estimates; the ratio solve_ivp / batched fails only below 1x.

Run: ``python bench/bench_calibrate.py`` (``--jumps 30 --repeats 3``; ``--quick``: 4 jumps with
0.1 s rests at 200 Hz, one run each, without the solve_ivp fit). With ``--coverage 20`` it runs
the coverage study of the intervals instead (20 fits of C_y and slip on fresh recordings).
"""
from __future__ import annotations

import argparse
from collections.abc import Sequence
import os
import pathlib
import statistics
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from trident_sim.controller import PulseCommand
from trident_sim.integrator import BatchIntegrator, Context, PulseArrays, rest_state
from trident_sim.params import RobotParams
from trident_sim.studies import identify
from trident_sim.studies.recordings import MeasuredJump
from trident_sim.studies.synthetic import lab_pulses, record_jumps, recording_from_raw

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402


def solve_ivp_jump(integ: BatchIntegrator, jump: MeasuredJump, rtol: float, atol: float
                   ) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Simulate one jump, rest included, with solve_ivp; return step times, states, landings."""
    p = jump.pulse
    cmd = PulseCommand(p)
    bps = [cmd.t_compress, cmd.t_extend_end, cmd.duration]
    pulses = PulseArrays(*(np.array([v]) for v in (p.gamma_max, p.omega_c, p.omega_e,
                                                   p.rest_time)))
    y = rest_state(1, jump.theta0)[0]
    t, seg, flight = 0.0, 0, False
    ts, ys = [np.array([0.0])], [y[None]]
    lift_y = np.nan
    landings: list[float] = []

    def ctx(seg: int, flight: bool) -> Context:
        return Context(pulses, pulses.breakpoints, np.array([seg]), np.array([flight]))

    def rhs(tt: float, yy: np.ndarray, seg: int, flight: bool) -> tuple[np.ndarray, float]:
        f, fy, _ = integ.rhs(np.array([tt]), yy[None], ctx(seg, flight))
        return f[0], float(fy[0])

    def rises(tt: float, yy: np.ndarray, seg: int) -> bool:
        y0 = yy.copy()
        y0[5:7] = 0.0
        return rhs(tt, y0, seg, True)[0][6] > 0.0

    t_max = cmd.duration  # the recording ends with the rest (identify.simulate_variants)
    while True:
        while seg < 3 and bps[seg] <= t:
            seg += 1
        if not flight and rhs(t, y, seg, False)[1] <= 0.0 and rises(t, y, seg):
            flight, lift_y = True, y[1]
            y = y.copy()
            y[5:7] = 0.0
        if seg >= 3 and not flight:
            break
        t_end = min(bps[seg] if seg < 3 else t_max, t_max)

        def fun(tt: float, yy: np.ndarray, seg: int = seg, flight: bool = flight) -> np.ndarray:
            return rhs(tt, yy, seg, flight)[0]

        def guard(tt: float, yy: np.ndarray, seg: int = seg, flight: bool = flight) -> float:
            return yy[6] if flight else rhs(tt, yy, seg, False)[1]
        guard.terminal = True
        guard.direction = -1
        sol = solve_ivp(fun, (t, t_end), y, method='RK45', rtol=rtol, atol=atol, events=guard)
        ts.append(sol.t)
        ys.append(sol.y.T)
        if sol.t_events[0].size:
            t, y = float(sol.t_events[0][0]), sol.y_events[0][0].copy()
            if flight:  # apex: plastic landing and the slip rule, as the batched run
                yy = y[None].copy()
                fl = np.array([True])
                integ.attach(np.array([0]), yy, fl, np.array([y[1] - lift_y]))
                landings.append(t)
                y, flight = yy[0], False
            elif rises(t, y, seg):
                flight, lift_y = True, y[1]
                y[5:7] = 0.0
            ts.append(np.array([t]))
            ys.append(y[None])
            continue
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        if t >= t_max:
            break
    return np.concatenate(ts), np.concatenate(ys), landings


def solve_ivp_simulate(params: RobotParams, jumps: Sequence[MeasuredJump], *,
                       rtol: float = 1e-6, atol: float = 1e-9) -> identify.Simulated:
    """Per-jump solve_ivp stand-in for :func:`identify.simulate_jumps` (same outputs)."""
    integ = BatchIntegrator(params, rtol=rtol, atol=atol)
    gammas, currents, weights, apex, dx, dy = [], [], [], [], [], []
    for jump in jumps:
        t, y, landings = solve_ivp_jump(integ, jump, rtol, atol)
        weights.append(identify.landing_taper(jump.t_current, landings))
        order = np.argsort(t, kind='stable')
        t, y = t[order], y[order]
        gammas.append(identify.joint_angles_at(jump.t, t, y))
        currents.append(identify.motor_currents_at(params, jump.pulse, jump.t_current, t, y))
        keep = np.append(np.diff(t) > 0.0, True)
        t, y = t[keep], y[keep]
        y0 = rest_state(1, jump.theta0)[0]
        apex.append(np.max(np.interp(jump.t_head, t, y[:, 1])) - y0[1])
        dx.append(np.mean(np.interp(jump.t_end, t, y[:, 0])) - y0[0])
        dy.append(np.mean(np.interp(jump.t_end, t, y[:, 1])) - y0[1])
    return identify.Simulated(gammas, currents, weights, np.array(apex), np.array(dx),
                              np.array(dy))


def coverage_study(trials: int, jumps: int) -> None:
    """Repeated fits of C_y and slip on fresh recordings: how often the 95% intervals cover.

    The full form of test_calibrate's coverage check (which runs a few slip-only trials):
    seeds 500.., ``jumps`` jumps each, the truth C_y x1.5 and slip 7 mm (reachable exactly).
    """
    base = RobotParams()
    truth = RobotParams(c_y=1.5 * base.c_y, slip=0.007)
    true = {'c_y': truth.c_y, 'slip': truth.slip}
    hits = {name: 0 for name in true}
    t0 = time.perf_counter()
    for seed in range(500, 500 + trials):
        raw = record_jumps(truth, lab_pulses(jumps), np.random.default_rng(seed))
        cal = identify.calibrate(base, recording_from_raw(raw, truth).jumps, tuple(true))
        for k, name in enumerate(cal.names):
            lo, hi = cal.ci95[k]
            hits[name] += bool(lo <= true[name] <= hi)
    print(f'coverage of the 95% intervals, {trials} trials of {jumps} jumps '
          f'({time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f}):')
    for name, h in hits.items():
        print(f'  {name:<6} {h} of {trials} ({100.0 * h / trials:.0f}%)')


def main() -> None:
    """Run the benchmark and print medians and their ratio."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--jumps', type=int, default=30)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--joint-rate', type=float, default=1000.0,
                    help='[Hz] joint-angle and current sample rate (firmware: 1000)')
    ap.add_argument('--rest', type=float, default=0.3, help='[s] rest of every pulse')
    ap.add_argument('--ways', default='batched,one batch per point,solve_ivp per jump',
                    help='comma-separated subset of the ways to run')
    ap.add_argument('--coverage', type=int, default=0, metavar='TRIALS',
                    help='instead: the coverage study of the intervals over TRIALS fits of '
                    '5 jumps each (docs/calibration.md#checks)')
    add_quick_flag(ap, '4 jumps with 0.1 s rests at 200 Hz, batched vs one batch per point')
    args = ap.parse_args()
    if args.coverage:
        coverage_study(args.coverage, 5)
        return
    if args.quick:
        # the simulated rest sets the steps (calibrate integrates through it): short rests
        # and 200 Hz channels keep the quick mode near half a minute (solve_ivp per jump,
        # RK45 through the stiff rests and several times slower, runs in the full mode only)
        args.jumps, args.repeats, args.rest, args.joint_rate = 4, 1, 0.1, 200.0
        args.ways = 'batched,one batch per point'
    oracle = Oracle('bench_calibrate')
    base = RobotParams()
    truth = RobotParams(c_y=1.5 * base.c_y, slip=0.007, tau_stall=0.85 * base.tau_stall)
    raw = record_jumps(truth, lab_pulses(args.jumps, args.rest), np.random.default_rng(7),
                       joint_rate=args.joint_rate)
    jumps = recording_from_raw(raw, truth).jumps
    fit = ('c_y', 'slip', 'stall_scale')
    shipped = identify.simulate_variants

    def one_batch_each(variants, jumps, **kw):  # type: ignore[no-untyped-def]
        return [shipped([v], jumps, **kw)[0] for v in variants]

    def per_jump(variants, jumps, **kw):  # type: ignore[no-untyped-def]
        return [solve_ivp_simulate(v, jumps, **kw) for v in variants]

    runs = {'batched': shipped, 'one batch per point': one_batch_each,
            'solve_ivp per jump': per_jump}
    runs = {k: v for k, v in runs.items() if k in args.ways.split(',')}
    times: dict[str, list[float]] = {label: [] for label in runs}
    results = {}
    # Where the batched fit's time goes: the integrator (its steps: the slowest jump of a
    # batch, a float or rest held by the stiff drag) or the per-sample work around it.
    spent = {'integrator': 0.0, 'iterations': 0, 'batches': 0}
    run = BatchIntegrator.run

    def timed_run(self, *a, **kw):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = run(self, *a, **kw)
        spent['integrator'] += time.perf_counter() - t0
        spent['iterations'] += int(out.n_steps.max())
        spent['batches'] += 1
        return out
    for _ in range(args.repeats):
        for label, sim in runs.items():
            identify.simulate_variants = sim
            if label == 'batched':
                BatchIntegrator.run = timed_run  # type: ignore[method-assign]
            try:
                t0 = time.perf_counter()
                cal = identify.calibrate(base, jumps, fit)
                times[label].append(time.perf_counter() - t0)
            finally:
                identify.simulate_variants = shipped
                BatchIntegrator.run = run  # type: ignore[method-assign]
            results[label] = cal
    samples = sum(j.t.size + j.t_current.size for j in jumps)
    print(f'calibration of {", ".join(fit)} from {len(jumps)} jumps ({args.joint_rate:.0f} Hz, '
          f'{samples} joint and current samples, rest {args.rest} s), {args.repeats} runs '
          f'each, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}')
    for label, ts in times.items():
        cal = results[label]
        est = ', '.join(f'{n} {v:.5g} +- {cal.t95 * s:.2g}' for n, v, s in
                        zip(cal.names, cal.estimate, cal.std, strict=True))
        print(f'  {label:<20} median {statistics.median(ts):7.2f} s  (runs '
              f'{", ".join(f"{x:.2f}" for x in ts)}; {cal.evaluations} evaluations)  {est}')
    if spent['batches']:
        total = sum(times['batched'])
        print(f'  batched: {spent["integrator"]:.1f} s of {total:.1f} s in the integrator, '
              f'{spent["batches"]} batches, {spent["iterations"] / spent["batches"]:.0f} steps '
              'of the slowest jump per batch')
    for label in ('one batch per point', 'solve_ivp per jump'):
        if label not in times or 'batched' not in times:
            continue
        ratio = statistics.median(times[label]) / statistics.median(times['batched'])
        print(f'  ratio {label} / batched: {ratio:.1f}x')
    ref = results['batched']
    # the recording's truth (a fixed seed: the outcome is reproducible, not a coverage study)
    true = [truth.c_y, truth.slip, truth.tau_stall / base.tau_stall]
    covered = [abs(v - t) <= ref.t95 * sd for v, t, sd in
               zip(ref.estimate, true, ref.std, strict=True)]
    oracle.check('batched 95% intervals cover the truth', all(covered), ', '.join(
        f'{n} {v:.5g} vs {t:.5g}' for n, v, t in zip(ref.names, ref.estimate, true,
                                                      strict=True)))
    for label in ('one batch per point', 'solve_ivp per jump'):
        if label not in results:
            continue  # not run (--ways, or --quick without the solve_ivp fit)
        off = [f'{n} {abs(v - r) / (ref.t95 * sd):.2f}' for n, v, r, sd in
               zip(ref.names, results[label].estimate, ref.estimate, ref.std, strict=True)]
        inside = all(abs(v - r) <= ref.t95 * sd for v, r, sd in
                     zip(results[label].estimate, ref.estimate, ref.std, strict=True))
        oracle.check(f'{label} estimates within the batched 95% intervals', inside,
                     'distance / half-width: ' + ', '.join(off))
    if 'solve_ivp per jump' in times:
        oracle.ratio('solve_ivp per jump / batched time',
                     statistics.median(times['solve_ivp per jump'])
                     / statistics.median(times['batched']))
    oracle.finish()


if __name__ == '__main__':
    main()
