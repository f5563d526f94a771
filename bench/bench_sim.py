"""Benchmarks of trident_sim against plain baselines measured in the same run.

1. One jump: the batched integrator (one point) vs ``baseline_sim.baseline_jump`` (scipy
   ``solve_ivp`` RK45, the 9x9 Newton-Euler solve in every RHS call), same rtol/atol.
2. The full 880-point sweep (all cores) vs the baseline. The baseline would take minutes for
   all 880 points on this shared 2-core machine, so it is timed on a documented stratified
   subset: one random gamma_max (seeded) for each of the 55 omega_C values. Its total is
   estimated as sum over omega_C of 16 x (time of that column's sampled point); the run time
   of a jump depends mostly on omega_C (the compression time). Every subset point must agree
   with the fast sweep within 0.1 mm. The fast sweep runs three times, interleaved with
   thirds of the subset (the machine is shared; its load changes); its median is used. CPU
   times (this process and the sweep workers) are reported beside the wall times. Peak memory
   of the fast sweep (largest of parent and workers) is reported too.
3. sim_node unthrottled (real_time_factor 0, 1 kHz PD loop, 200 Hz telemetry, 100 Hz markers,
   /clock) climbing with vertical pulses: simulated seconds per wall second (baseline: real
   time, 1.0).

The baseline models what the project models, joint stops included (baseline_sim.py);
``--no-stops`` compares both with the stops switched off (``joint_stop: none``). The output
says which.

Oracle (benchcheck.py): the one jump and every subset point agree with the baseline within
0.1 mm; sim_node's head climbed; ratios fail only below 1x (sim_node: slower than real time).

Run: ``python bench/bench_sim.py`` (``--quick``: the CI check, one round of a 176-point sweep,
every 5th omega_C, with an 11-point subset, 3 one-jump repeats, node 2 s).
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import resource
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from baseline_sim import baseline_jump  # noqa: E402
from benchcheck import Oracle, add_quick_flag  # noqa: E402

from trident_common.pulse import Pulse  # noqa: E402
from trident_sim.model import simulate_jump  # noqa: E402
from trident_sim.params import RobotParams  # noqa: E402
from trident_sim.studies.sweep import grid, run_grid  # noqa: E402

DEG = math.pi / 180
RTOL, ATOL = 1e-6, 1e-9
OMEGA_E = 900 * DEG
AGREE = 1e-4  # [m] every compared apex displacement, fast vs baseline


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the sweep workers)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def bench_jump(p: RobotParams, repeats: int, oracle: Oracle) -> None:
    pulse = Pulse(90 * DEG, 1000 * DEG, OMEGA_E)
    fast, base = [], []
    for _ in range(repeats):  # interleaved, so load changes hit both alike
        t0 = time.process_time()
        r = simulate_jump(p, pulse, rtol=RTOL, atol=ATOL)
        fast.append(time.process_time() - t0)
        t0 = time.process_time()
        b = baseline_jump(p, pulse, rtol=RTOL, atol=ATOL)
        base.append(time.process_time() - t0)
    mf, mb = statistics.median(fast), statistics.median(base)
    print('== one jump (gamma_max 90 deg, omega_C 1000 deg/s, drag, rtol 1e-6)')
    print(f'   trident_sim  median {mf * 1e3:8.1f} ms CPU over {repeats}')
    print(f'   baseline     median {mb * 1e3:8.1f} ms CPU ({b.n_rhs} RHS calls, 9x9 each)')
    ddy, ddx = abs(r.apex_dy - b.apex_dy) * 1e3, abs(r.apex_dx - b.apex_dx) * 1e3
    print(f'   ratio        {mb / mf:8.1f}x   |d apex_dy| {ddy:.4f} mm   |d apex_dx| {ddx:.4f} mm')
    oracle.within('one jump agrees with the baseline', round(max(ddy, ddx), 5), AGREE * 1e3,
                  'mm')
    oracle.ratio('one jump, baseline / trident_sim CPU', mb / mf)


def bench_sweep(p: RobotParams, per_column: int, seed: int, oracle: Oracle, rounds: int = 3,
                column_step: int = 1) -> None:
    gammas = np.arange(15, 91, 5) * DEG
    omegas = np.arange(70, 3851, 70)[::column_step] * DEG  # --quick: every 5th column
    g, w = grid(gammas, omegas)
    n_g = len(gammas)
    rng = np.random.default_rng(seed)
    picks = [(j, rng.choice(n_g, per_column, replace=False)) for j in range(len(omegas))]
    if column_step > 1:  # every other subset point at 90 deg, where the joints hit their stops
        picks = [(j, np.array([n_g - 1]) if j % 2 else rows) for j, rows in picks]
    # Rounds interleave a fast sweep with a third of the baseline subset, so that changes of
    # the machine's load hit both sides alike; the fast figure is the median of the rounds.
    fast_wall, fast_cpu, peak_mb = [], [], 0.0
    est, est_cpu, worst, times = 0.0, 0.0, 0.0, []
    fast = None
    for r in range(rounds):
        cpu0, t0 = _cpu(), time.perf_counter()
        fast = run_grid(p, gammas, omegas, OMEGA_E, rtol=RTOL, atol=ATOL)
        fast_wall.append(time.perf_counter() - t0)
        fast_cpu.append(_cpu() - cpu0)
        peak_mb = max(peak_mb, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                      resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0)
        for j, rows in picks[r::rounds]:
            col, col_cpu = [], []
            for i in rows:
                k = i * len(omegas) + j
                t1, c1 = time.perf_counter(), time.process_time()
                b = baseline_jump(p, Pulse(g[k], w[k], OMEGA_E), rtol=RTOL, atol=ATOL)
                col.append(time.perf_counter() - t1)
                col_cpu.append(time.process_time() - c1)
                dy, dx = (0.0, 0.0) if math.isnan(b.apex_dy) else (b.apex_dy, b.apex_dx)
                worst = max(worst, abs(dy - fast['apex_dy_m'][k]), abs(dx - fast['apex_dx_m'][k]))
            times += col
            est += n_g * statistics.mean(col)
            est_cpu += n_g * statistics.mean(col_cpu)
    t_fast, cpu_fast = statistics.median(fast_wall), statistics.median(fast_cpu)
    n_sub = len(times)
    cores = os.cpu_count()
    print(f'== sweep: {len(g)} points ({n_g} gamma_max x {len(omegas)} omega_C), drag, rtol 1e-6, '
          f'{cores} cores')
    print(f'   trident_sim  median {t_fast:6.2f} s wall over {rounds} runs '
          f'({", ".join(f"{x:.1f}" for x in fast_wall)}), peak memory {peak_mb:.0f} MB')
    print(f'   baseline     {sum(times):8.2f} s for a stratified subset of {n_sub} points '
          f'(median {statistics.median(times) * 1e3:.0f} ms/point)')
    print(f'                {est:8.1f} s estimated for all {len(g)} points, one process')
    print(f'   ratio        {est / t_fast:8.1f}x wall (baseline on one core), '
          f'{est / cores / t_fast:.1f}x (baseline ideally split over {cores} cores)')
    print(f'   CPU time     trident_sim {cpu_fast:.2f} s (all processes), baseline '
          f'{est_cpu:.1f} s estimated: ratio {est_cpu / cpu_fast:.1f}x (robust to the load)')
    print(f'   agreement    max |d| over the subset {worst * 1e3:.5f} mm (limit 0.1 mm): '
          f'{"OK" if worst < AGREE else "FAIL"}')
    oracle.within(f'sweep agrees with the baseline on {n_sub} points', round(worst * 1e3, 5),
                  AGREE * 1e3, 'mm')
    oracle.ratio('sweep, baseline / trident_sim CPU', est_cpu / cpu_fast)


def bench_node(sim_seconds: float, oracle: Oracle) -> None:
    os.environ.setdefault('ROS_DOMAIN_ID', str(90 + os.getpid() % 10))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from trident_sim.sim_node import SimNode

    ctx = Context()
    rclpy.init(context=ctx)
    node = SimNode(context=ctx, parameter_overrides=[Parameter('real_time_factor', value=0.0)])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    backend = node._backend
    backend.enable()
    for i in range(14):
        backend.submit(Pulse(90 * DEG, (-1) ** i * 1000 * DEG, OMEGA_E, 0.05, id=i))
    y0 = backend.plant.state.head[1]
    t_sim0, t0, c0 = backend.t, time.perf_counter(), time.process_time()
    while backend.t - t_sim0 < sim_seconds:
        ex.spin_once(timeout_sec=0.1)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    climbed = backend.plant.state.head[1] - y0  # the head starts where the robot file puts it
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    rtf = (backend.t - t_sim0) / wall
    print('== sim_node unthrottled (1 kHz PD, 200 Hz joint_states+motor_state+/clock, '
          '100 Hz markers)')
    print(f'   {backend.t - t_sim0:.1f} s simulated in {wall:.2f} s wall: {rtf:.1f}x real time '
          f'(baseline: real time 1.0x; target >= 20x); head climbed {climbed * 1e3:.0f} mm')
    print(f'   CPU time {cpu:.2f} s (threads of this process): {(backend.t - t_sim0) / cpu:.1f}x '
          f'real time per CPU second (robust to the load)')
    oracle.check('sim_node climbed', climbed > 0.0, f'head {climbed * 1e3:.0f} mm up')
    oracle.ratio('sim_node faster than real time', rtf)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    add_quick_flag(ap, 'one round of a 176-point sweep (every 5th omega_C) with an 11-point '
                   'subset, 3 one-jump repeats, node 2 s')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--no-stops', action='store_true',
                    help='compare both with the joint stops switched off (joint_stop: none)')
    args = ap.parse_args()
    oracle = Oracle('bench_sim')
    p = RobotParams(joint_stop='none') if args.no_stops else RobotParams()
    if p.stops:
        print(f'model: joint stops on in both (joint_stop {p.joint_stop}, K {p.stop_stiffness:g} '
              f'N*m/rad, C {p.stop_damping:g} N*m*s/rad at +-{math.degrees(p.joint_limit):g} '
              'deg) in the jump and sweep benchmarks; the baseline models them too')
    else:
        print('model: joint stops switched off in both (joint_stop none) in the jump and sweep '
              'benchmarks')
    bench_jump(p, 3 if args.quick else 7, oracle)
    if args.quick:
        bench_sweep(p, 1, args.seed, oracle, rounds=1, column_step=5)
    else:
        bench_sweep(p, 1, args.seed, oracle)
    bench_node(2.0 if args.quick else 4.0, oracle)
    oracle.finish()


if __name__ == '__main__':
    main()
