"""Scale of the study engine: a 3-D study (gamma_max x omega_C x L) three ways, same run.

1. engine, local processes (all cores, chunks of 256 points, Parquet part per chunk);
2. engine, a 2-worker ``distributed.LocalCluster`` (cluster start-up timed apart);
3. baseline, the sweep path before the engine: one gamma_max x omega_C sweep per L value,
   each split into one interleaved batch per core on a fresh ``multiprocessing.Pool`` (what
   ``sweep`` did for its 2-D grid), results kept in memory.

Reported: wall time, points/s, the ratio to the baseline, and the scheduler overhead per
chunk, measured two ways: (a) the worker time not spent integrating, per chunk,
``(wall x workers - sum of chunk compute times) / chunks`` (dispatch, transfer, Parquet writing
in the client, and the idle tail at the end); (b) the round trip of an empty task through each
executor (200 tasks). The engine's two executors must agree bit for bit; the baseline's batches
are cut differently, so its largest difference is shown.

From the measured cost per chunk it projects a 10^7-point study on 64 cores (assumptions
printed with it).

Run: ``python bench/bench_study_scale.py`` (2,000 points, 3 rounds, a few minutes on a shared
2-core machine);
``--full`` runs the 10^5-point study the issue names (20 x 50 x 100; ~10 min per executor on
a shared 2-core machine). ``--quick`` (the CI check): a 60-point study (chunks of 16), one
round. Oracle (bench/benchcheck.py): local == LocalCluster bit for bit, the baseline within
0.1 mm of apex_dy.
"""
from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import pathlib
import statistics
import sys
import tempfile
import time

import numpy as np

from trident_sim.params import RobotParams
from trident_sim.studies import engine, sweep
from trident_sim.studies.engine import DaskExecutor, LocalExecutor, run_study
from trident_sim.studies.space import DEG, range_axis

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from benchcheck import Oracle, add_quick_flag  # noqa: E402

RTOL, ATOL = 1e-6, 1e-9
OMEGA_E = 900 * DEG


def study_axes(full: bool) -> list[engine.Axis]:
    """gamma_max x omega_C x L: 10 x 20 x 10 = 2,000 points, or 20 x 50 x 100 = 10^5."""
    if full:
        return [range_axis('gamma_max', 15.0, 90.0, 75.0 / 19, 'gamma'),
                range_axis('omega_c', 70.0, 3500.0, 70.0, 'omega'),
                range_axis('L', 0.10, 0.298, 0.002, 'L')]
    return [range_axis('gamma_max', 15.0, 90.0, 75.0 / 9, 'gamma'),
            range_axis('omega_c', 175.0, 3500.0, 175.0, 'omega'),
            range_axis('L', 0.10, 0.28, 0.02, 'L')]


def quick_axes() -> list[engine.Axis]:
    """gamma_max x omega_C x L: 3 x 10 x 2 = 60 points (--quick)."""
    return [range_axis('gamma_max', 30.0, 90.0, 30.0, 'gamma'),
            range_axis('omega_c', 350.0, 3500.0, 350.0, 'omega'),
            range_axis('L', 0.10, 0.28, 0.18, 'L')]


def _noop(x: int) -> int:
    return x


def task_round_trip(executor: LocalExecutor | DaskExecutor, n: int = 200) -> float:
    """Seconds per empty task through ``executor`` (submit, run, return)."""
    got = []
    t0 = time.perf_counter()
    executor.run(lambda i: i, list(range(n)), got.append, fn=_noop)
    assert sorted(got) == list(range(n))
    return (time.perf_counter() - t0) / n


def overhead_per_chunk(report: engine.RunReport, workers: int) -> float:
    """Worker seconds per chunk not spent integrating."""
    return (report.wall_s * workers - report.compute_s) / report.computed


def _baseline_part(job: tuple) -> tuple[np.ndarray, np.ndarray]:
    idx, params, g, w = job
    return idx, sweep.sweep_batch(params, g, w, OMEGA_E, rtol=RTOL, atol=ATOL)['apex_dy_m']


def baseline(study: engine.Study, workers: int) -> tuple[float, np.ndarray]:
    """The pre-engine path: one 2-D sweep per L, one interleaved batch per core."""
    lengths = next(a for a in study.axes if a.name == 'L').values
    g, w = sweep.grid(*(next(a for a in study.axes if a.name == n).values
                        for n in ('gamma_max', 'omega_c')))
    n = len(g)
    dy = np.empty(len(lengths) * n)
    ctx = mp.get_context('fork')
    t0 = time.perf_counter()
    for k, L in enumerate(lengths):
        params = RobotParams(L=L)
        parts = [np.arange(j, n, workers) for j in range(workers)]
        with ctx.Pool(workers) as pool:
            for idx, values in pool.map(_baseline_part,
                                        [(idx, params, g[idx], w[idx]) for idx in parts]):
                dy[k * n + idx] = values
    return time.perf_counter() - t0, dy


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--full', action='store_true', help='the 10^5-point study')
    ap.add_argument('--chunk-size', type=int, default=sweep.CHUNK_SIZE)
    ap.add_argument('--rounds', type=int, default=3, help='interleaved repeats (default 3)')
    add_quick_flag(ap, 'a 60-point study in chunks of 16, one round')
    args = ap.parse_args()
    if args.quick:
        args.rounds, args.chunk_size = 1, 16
    oracle = Oracle('bench_study_scale')
    cores = os.cpu_count() or 1
    study = sweep.make_study({'75:1': engine.robot_fields(RobotParams())}, '75:1',
                             quick_axes() if args.quick else study_axes(args.full),
                             omega_e=OMEGA_E, rtol=RTOL, atol=ATOL, chunk_size=args.chunk_size)
    print(f'== study: {sweep.describe(study)}; {cores} cores, {args.rounds} rounds '
          f'interleaved (the machine is shared), medians')
    # The LocalCluster lives only for its own run, so that its processes and the client's
    # scheduler thread do not share the cores with the other two paths.
    local, rounds, startups = LocalExecutor(), [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            out_l, out_d = pathlib.Path(tmp) / f'local{r}', pathlib.Path(tmp) / f'dask{r}'
            rep_local = run_study(study, out_l, local)
            t0 = time.perf_counter()
            with DaskExecutor('local:2') as dask:
                startups.append(time.perf_counter() - t0)
                rep_dask = run_study(study, out_d, dask)
                if r == args.rounds - 1:
                    rt_dask = task_round_trip(dask)
            t_base, dy_base = baseline(study, cores)
            rounds.append((rep_local, rep_dask, t_base))
        results = {'local': engine.columns(engine.load_results(out_l)[1]),
                   'dask': engine.columns(engine.load_results(out_d)[1])}
        rt_local = task_round_trip(local)
    startup = statistics.median(startups)

    def med(f: object) -> float:
        return statistics.median(f(x) for x in rounds)
    t_base = med(lambda x: x[2])
    rep_local = min(rounds, key=lambda x: abs(x[0].wall_s - med(lambda y: y[0].wall_s)))[0]
    rep_dask = min(rounds, key=lambda x: abs(x[1].wall_s - med(lambda y: y[1].wall_s)))[1]
    n = study.n_points
    same = all(np.array_equal(results['local'][c], results['dask'][c], equal_nan=True)
               for c in results['local'] if results['local'][c].dtype.kind == 'f')
    diff = np.nanmax(np.abs(results['local']['apex_dy_m'] - dy_base))
    chunk = statistics.median(rep_local.chunk_s)
    print(f'   {"path (median run)":<34} {"wall [s]":>9} {"points/s":>9} {"vs base":>8} '
          f'{"overhead/chunk (a)":>19} {"empty task (b)":>15}')
    for name, wall, ovh, rt in (
            (f'engine, {cores} local processes', rep_local.wall_s,
             overhead_per_chunk(rep_local, local.workers), rt_local),
            ('engine, LocalCluster 2 workers', rep_dask.wall_s,
             overhead_per_chunk(rep_dask, 2), rt_dask),
            (f'baseline: sweep per L, {cores} batches', t_base, None, None)):
        o = f'{ovh * 1e3:16.1f} ms' if ovh is not None else f'{"-":>19}'
        r = f'{rt * 1e3:12.2f} ms' if rt is not None else f'{"-":>15}'
        print(f'   {name:<34} {wall:9.2f} {n / wall:9.0f} {t_base / wall:7.2f}x {o} {r}')
    per_point = rep_local.compute_s / n
    write_ms = rep_local.write_s / rep_local.computed * 1e3
    print(f'   {study.n_chunks} chunks of {n // study.n_chunks} points (chunk size '
          f'{study.chunk_size}, dealt per L); median chunk compute {chunk:.2f} s, '
          f'{per_point * 1e3:.1f} ms/point; Parquet writing in the client {write_ms:.1f} '
          f'ms/chunk; LocalCluster start-up {startup:.1f} s (not in its wall time)')
    print(f'   local == LocalCluster bit for bit: {"yes" if same else "NO"}; baseline max '
          f'|d apex_dy| {diff * 1e3:.2e} mm (other batch cuts)')
    # Projection: every chunk costs its measured compute plus the LocalCluster's per-chunk
    # overhead, spread perfectly over 64 workers.
    big, workers = 10 ** 7, 64
    chunks = math.ceil(big / study.chunk_size)
    per_chunk = per_point * study.chunk_size + max(overhead_per_chunk(rep_dask, 2), 0.0)
    t_proj = chunks * per_chunk / workers
    write = chunks * rep_local.write_s / rep_local.computed
    print(f'== projection: 10^7 points on {workers} cores: {chunks} chunks x '
          f'{per_chunk:.2f} s / {workers} = {t_proj / 60:.0f} min '
          f'({t_proj / 3600:.1f} h); one client writes the parts in {write / 60:.0f} min, '
          f'overlapped')
    print('   assumptions: 64 worker processes, each as fast per core as this machine '
          'measured under its load; the same mix of points (cost per point as above); '
          'chunks of the same size; the Dask overhead per chunk measured here (a); the '
          'scheduler dispatching far faster than 64 / chunk time (it did '
          f'{1 / rt_dask:.0f} empty tasks/s here); one client writing all parts')
    oracle.check('local == LocalCluster bit for bit', same)
    oracle.within('baseline max |d apex_dy|', round(diff * 1e3, 6), 0.1, 'mm')
    oracle.finish()
    return 0


if __name__ == '__main__':
    sys.exit(main())
