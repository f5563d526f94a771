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

``--memory``: the client's memory against the study's size, on a separately started
``dask scheduler`` and 2 ``dask worker`` processes (so that the client process holds the
client alone). Each size runs in a fresh process whose peak RSS (``ru_maxrss``) is reported:
10^5 and 10^6 points run to the end through the windowed engine with a stand-in kernel (it
returns result columns of the real size and types without integrating: the client's work,
its transfers and its Parquet writing are real, the physics is measured above); 10^7 is a dry
run that submits through the window, takes 200 results and cancels. Beside them, the baseline:
the engine before the window, every chunk built and submitted up front (10^6 and 10^7,
submitted then cancelled). Then the memory to read a finished study back (bytes per row,
measured at 10^6), the input of the engine's size estimate.

``--memory`` on the shared 2-core development machine (load average 10-16; client peak RSS,
from a start of 104 MiB with the engine, dask and pyarrow imported):

====================  ======  =====================  =====================
points                chunks  windowed engine        baseline: all submitted
====================  ======  =====================  =====================
10^5                     400  189 MiB (ran, 57 s)    -
10^6                   4,000  195 MiB (ran, 694 s)   175 MiB (107 s)
10^7                  40,000  189 MiB (dry, 19 s)    505 MiB (846 s)
====================  ======  =====================  =====================

Reading a finished 10^6-point study back: 407 bytes per row of client memory.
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


def memory_study(points: int) -> engine.Study:
    """gamma_max 20 x omega_C 50 x L (points / 1000 values): 10^5, 10^6 or 10^7 points."""
    n_l = points // 1000
    axes = [range_axis('gamma_max', 15.0, 90.0, 75.0 / 19, 'gamma'),
            range_axis('omega_c', 70.0, 3500.0, 70.0, 'omega'),
            range_axis('L', 0.1, 0.1 + (n_l - 1) * 1e-5, 1e-5, 'L')]
    return sweep.make_study({'75:1': engine.robot_fields(RobotParams())}, '75:1', axes,
                            omega_e=OMEGA_E, rtol=RTOL, atol=ATOL)


def stand_in(chunk: engine.Chunk) -> engine.ChunkResult:
    """A chunk's result of the real size and types, without integrating (client cost only)."""
    n = len(chunk.points)
    cols = {col: np.zeros(n, dtype=bool if name == 'lifted_off' else float) + chunk.index
            for name, col in engine.OUTPUTS.items()}
    return engine.ChunkResult(chunk.index, chunk.points, cols, 0.0)


def _peak_mib() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def memory_child(address: str, points: int, mode: str) -> None:
    """Run one measurement in this (fresh) process; print one JSON line."""
    import json

    from distributed import Client

    study = memory_study(points)
    base = _peak_mib()
    t0 = time.perf_counter()
    extra: dict[str, float] = {}
    with DaskExecutor(address) as ex, tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / 'study'
        if mode == 'window':
            run_study(study, out, ex, kernel=stand_in)
            peak = _peak_mib()
            table = engine.load_results(out)[1]
            cols = engine.columns(table)  # what the sweep CLI holds for its CSV and plots
            rows = len(cols['point'])
            extra['read_back_bytes_per_row'] = (_peak_mib() - peak) * 2 ** 20 / rows
            extra['parquet_bytes_per_row'] = sum(
                f.stat().st_size for f in (out / engine.RESULTS).iterdir()) / rows
            del cols, table
        elif mode == 'window-dry':
            def stop(res: engine.ChunkResult, seen: list = []) -> None:  # noqa: B006
                seen.append(res.index)
                if len(seen) >= 200:
                    raise KeyboardInterrupt
            try:
                run_study(study, out, ex, kernel=stand_in, on_chunk=stop)
            except KeyboardInterrupt:
                pass
            peak = _peak_mib()
        else:  # baseline: every chunk built and submitted up front, then cancelled
            client: Client = ex.client
            futures = [client.submit(stand_in, study.chunk(i), pure=False)
                       for i in range(study.n_chunks)]
            peak = _peak_mib()
            client.cancel(futures)
    print(json.dumps({'points': points, 'mode': mode, 'chunks': study.n_chunks,
                      'start_mib': base, 'peak_mib': peak,
                      'seconds': time.perf_counter() - t0, **extra}))


def memory_bench() -> int:
    """Client peak RSS against points, windowed engine vs submit-everything baseline."""
    import json
    import subprocess

    here = pathlib.Path(__file__).resolve()
    procs = []
    with tempfile.TemporaryDirectory() as tmp:
        info = pathlib.Path(tmp) / 'scheduler.json'
        try:
            procs.append(subprocess.Popen(
                [sys.executable, '-m', 'distributed.cli.dask_scheduler', '--scheduler-file',
                 str(info), '--host', '127.0.0.1', '--port', '0', '--dashboard-address',
                 '127.0.0.1:0'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            while not (info.is_file() and info.stat().st_size):
                time.sleep(0.1)
            address = json.loads(info.read_text())['address']
            procs.append(subprocess.Popen(
                [sys.executable, '-m', 'distributed.cli.dask_worker', address, '--nworkers',
                 '2', '--nthreads', '1', '--no-dashboard', '--host', '127.0.0.1'],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            rows = []
            for points, mode in ((10 ** 5, 'window'), (10 ** 6, 'window'),
                                 (10 ** 7, 'window-dry'), (10 ** 6, 'baseline'),
                                 (10 ** 7, 'baseline')):
                res = subprocess.run([sys.executable, str(here), '--memory-child', address,
                                      str(points), mode], capture_output=True, text=True,
                                     check=True)
                rows.append(json.loads(res.stdout.strip().splitlines()[-1]))
                r = rows[-1]
                print(f'   {r["points"]:>9} points {r["chunks"]:>6} chunks  {r["mode"]:<11} '
                      f'client peak RSS {r["peak_mib"]:7.0f} MiB (start {r["start_mib"]:.0f} '
                      f'MiB) in {r["seconds"]:6.1f} s', flush=True)
        finally:
            for proc in reversed(procs):
                proc.kill()
                proc.wait(30)
    by = {(r['points'], r['mode']): r for r in rows}
    w6, b6 = by[(10 ** 6, 'window')], by[(10 ** 6, 'baseline')]
    w7, b7 = by[(10 ** 7, 'window-dry')], by[(10 ** 7, 'baseline')]
    print(f'== client memory: windowed 10^5 -> 10^6 -> 10^7 (dry) '
          f'{by[(10 ** 5, "window")]["peak_mib"]:.0f} -> {w6["peak_mib"]:.0f} -> '
          f'{w7["peak_mib"]:.0f} MiB; baseline (all submitted) 10^6 {b6["peak_mib"]:.0f} MiB, '
          f'10^7 {b7["peak_mib"]:.0f} MiB: {b7["peak_mib"] / w7["peak_mib"]:.1f}x the '
          f'window at 10^7')
    print(f'   measured at 10^6: reading the finished study back costs '
          f'{w6["read_back_bytes_per_row"]:.0f} bytes per row of client memory (engine '
          f'assumes ROW_BYTES = {engine.ROW_BYTES}); Parquet of the stand-in '
          f'{w6["parquet_bytes_per_row"]:.0f} bytes per row (constant columns compress: the '
          f'engine assumes {engine.PART_BYTES_PER_ROW} for real rows)')
    print('   inputs: peak RSS measured (ru_maxrss of a fresh client process); the stand-in '
          'kernel is assumed to cost the client what the real one does (same result sizes '
          'and types); 10^7 windowed is measured over its first 200 chunks (the window '
          'holds 4 chunks at any size)')
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--full', action='store_true', help='the 10^5-point study')
    ap.add_argument('--chunk-size', type=int, default=sweep.CHUNK_SIZE)
    ap.add_argument('--rounds', type=int, default=3, help='interleaved repeats (default 3)')
    add_quick_flag(ap, 'a 60-point study in chunks of 16, one round')
    ap.add_argument('--memory', action='store_true',
                    help='client memory against points (10^5, 10^6, 10^7) instead')
    ap.add_argument('--memory-child', nargs=3, metavar=('ADDRESS', 'POINTS', 'MODE'),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_child:
        memory_child(args.memory_child[0], int(args.memory_child[1]), args.memory_child[2])
        return 0
    if args.memory:
        return memory_bench()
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
