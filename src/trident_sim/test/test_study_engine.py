"""The study engine: same bits everywhere, killed workers, resume, Parquet metadata, --vary."""
from __future__ import annotations

import contextlib
from dataclasses import replace
import json
import os
import pathlib
import signal
import subprocess
import sys
import time
import urllib.request

import numpy as np
import psutil
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from trident_common.pulse import Pulse
from trident_sim.model import simulate_jump
from trident_sim.params import RobotParams
from trident_sim.studies import engine, sweep
from trident_sim.studies.engine import LocalExecutor, run_study
from trident_sim.studies.space import DEG, SpecError, parse_vary

# 3-D: 3 lengths x 2 gamma_max x 2 omega_C = 12 short jumps, 2 points per chunk = 6 chunks
VARY = ['--vary', 'L=0.16:0.2:0.02', '--vary', 'gamma_max=50:70:20',
        '--vary', 'omega_c=1500,3000']


def small_study(chunk_size: int = 2) -> engine.Study:
    args = sweep.build_parser().parse_args([*VARY, '--chunk-size', str(chunk_size)])
    return sweep.study_from_args(args)


def rows(out: pathlib.Path) -> dict[str, np.ndarray]:
    return engine.columns(engine.load_results(out)[1])


def assert_same_bits(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=a[name].dtype.kind == 'f'), name


@pytest.fixture(scope='module')
def reference(tmp_path_factory) -> dict[str, np.ndarray]:
    """The small study computed in this process, one chunk after the other."""
    out = tmp_path_factory.mktemp('reference')
    report = run_study(small_study(), out, LocalExecutor(1))
    assert report.computed == 6
    return rows(out)


def test_study_points_are_the_product_of_the_axes_in_si(reference):
    assert len(reference['point']) == 12
    assert np.array_equal(reference['point'], np.arange(12))
    assert sorted(set(reference['L_m'])) == pytest.approx([0.16, 0.18, 0.2])
    assert sorted(set(reference['gamma_max_rad'])) == pytest.approx([50 * DEG, 70 * DEG])
    assert sorted(set(reference['omega_c_rad_s'])) == pytest.approx([1500 * DEG, 3000 * DEG])
    # each row is the real model's jump for its parameters
    k = int(np.flatnonzero((reference['L_m'] == 0.2) & (reference['omega_c_rad_s'] == 1500 * DEG)
                           & (reference['gamma_max_rad'] == 70 * DEG))[0])
    one = simulate_jump(replace(RobotParams(), L=0.2), Pulse(70 * DEG, 1500 * DEG, 900 * DEG),
                        rtol=1e-6, atol=1e-9)
    assert reference['apex_dy_m'][k] == pytest.approx(one.apex_dy, abs=1e-5)
    assert reference['apex_dx_m'][k] == pytest.approx(one.apex_dx, abs=1e-5)
    assert np.ptp(reference['apex_dy_m'][reference['omega_c_rad_s'] == 1500 * DEG]) > 0.005


def test_local_pool_and_local_cluster_give_identical_bits(reference, tmp_path):
    run_study(small_study(), tmp_path / 'pool', LocalExecutor(2))
    assert_same_bits(rows(tmp_path / 'pool'), reference)
    report = sweep.run(small_study(), tmp_path / 'dask', cluster='local:2')
    assert report.computed == 6
    assert_same_bits(rows(tmp_path / 'dask'), reference)


def test_a_worker_killed_on_the_dask_cluster_still_gives_identical_bits(reference, tmp_path):
    killed = []
    with engine.DaskExecutor('local:2') as ex:
        def kill_a_busy_worker(res: engine.ChunkResult) -> None:
            if killed:
                return
            # a worker that holds chunks (any worker if the scheduler shows none yet)
            busy = [addr for addr, keys in ex.client.processing().items() if keys]
            pids = ex.client.run(os.getpid, workers=busy[:1] or None)
            pid = next(iter(pids.values()))
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
        report = run_study(small_study(), tmp_path, ex, on_chunk=kill_a_busy_worker)
    assert killed and report.computed == 6
    assert_same_bits(rows(tmp_path), reference)


def test_a_pool_worker_killed_mid_chunk_is_rescheduled(reference, tmp_path):
    killed = []

    def kill_the_workers(res: engine.ChunkResult) -> None:
        # all of them: whichever holds a chunk is killed mid-chunk, and chunks remain queued
        if not killed:
            me = psutil.Process()
            for child in me.children():
                if child.cmdline() != me.cmdline():
                    continue  # not a forked pool worker (e.g. multiprocessing's tracker)
                child.kill()
                killed.append(child.pid)
    ex = LocalExecutor(2)
    report = run_study(small_study(chunk_size=1), tmp_path, ex, on_chunk=kill_the_workers)
    assert killed and ex.rescheduled >= 1 and report.computed == 12
    assert_same_bits(rows(tmp_path), reference)


def test_resume_after_a_kill_computes_only_the_missing_chunks(reference, tmp_path):
    # 1 point per chunk: 12 chunks, so the study is still running when it is killed
    cmd = [sys.executable, '-m', 'trident_sim.studies.sweep', *VARY, '--chunk-size', '1',
           '--workers', '1', '--out', str(tmp_path), '--no-plots', '--quiet']
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    parts = tmp_path / engine.RESULTS
    deadline = time.monotonic() + 120
    while len(list(parts.glob('part-*.parquet'))) < 3:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, 'the study wrote no chunks'
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    have = len(list(parts.glob('part-*.parquet')))
    assert 3 <= have < 12
    study = engine.stored_study(tmp_path)
    assert study.n_chunks == 12
    with pytest.raises(engine.StudyError, match='chunks missing'):
        engine.load_results(tmp_path)
    report = sweep.run(study, tmp_path, workers=2, resume=True)
    assert (report.computed, report.skipped) == (12 - have, have)
    assert_same_bits(rows(tmp_path), reference)


def test_resume_cli_reports_the_chunks_it_computed(tmp_path, capsys):
    out = tmp_path / 'study'
    assert sweep.main([*VARY, '--chunk-size', '4', '--out', str(out), '--no-plots',
                       '--quiet']) == 0
    first = (out / engine.RESULTS / 'part-000001.parquet')
    first.unlink()
    assert sweep.main(['--resume', str(out), '--no-plots', '--quiet']) == 0
    assert 'computed 1 chunks (2 already done)' in capsys.readouterr().out
    assert first.is_file()


def test_parquet_metadata_round_trips_the_study(tmp_path):
    study = small_study()
    run_study(study, tmp_path, LocalExecutor(1))
    meta = pq.read_schema(tmp_path / engine.RESULTS / '_common_metadata').metadata
    desc = json.loads(meta[engine.META_KEY])
    assert desc['model_version'] == engine.model_version()
    assert [a['name'] for a in desc['axes']] == ['L', 'gamma_max', 'omega_c']
    assert desc['rtol'] == 1e-6 and desc['chunk_size'] == 2 and desc['n_points'] == 12
    assert desc['robots']['75:1']['c_y'] == RobotParams().c_y
    back = engine.stored_study(tmp_path)
    assert back.same_as(study) and back.axes == study.axes
    # an independent reader sees one partition per chunk and every row
    data = ds.dataset(tmp_path / engine.RESULTS, format='parquet')
    assert len(data.files) == 6 and data.count_rows() == 12


def test_resuming_another_study_is_refused(tmp_path):
    run_study(small_study(), tmp_path, LocalExecutor(1))
    with pytest.raises(engine.StudyError, match='another study: chunk_size: stored 2, flags 3'):
        run_study(small_study(chunk_size=3), tmp_path, LocalExecutor(1), resume=True)


@pytest.mark.parametrize(('spec', 'message'), [
    ('length=0.1:0.2:0.05', "unknown parameter 'length'"),
    ('L=0.2:0.1:0.05', 'empty range'),
    ('gamma_max=10:90:0', 'step 0 must be > 0'),
    ('omega_c=500:2000:400', 'does not divide the range'),
    ('L=18:20:1', 'L = 18 m is out of range'),
    ('gamma_max=0.5:1.5:0.5', 'out of range'),
    ('motor=50:1,60:1', "unknown motor preset '60:1'"),
    ('kp=a:b:c', 'not a number'),
    ('c_x', 'expected NAME=VALUE'),
])
def test_bad_vary_specs_are_named(spec, message, tmp_path, capsys):
    with pytest.raises(SpecError, match=message):
        parse_vary(spec)
    assert sweep.main(['--vary', spec, '--out', str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / engine.RESULTS).exists()


def test_plot_axes_must_be_varied(tmp_path, capsys):
    assert sweep.main([*VARY, '--plot', 'omega_c,kp', '--out', str(tmp_path)]) == 2
    assert '--plot omega_c,kp: need two different varied numeric axes' in \
        capsys.readouterr().err


def test_contours_over_two_axes_fix_or_maximise_the_third(reference, tmp_path):
    study = small_study()
    cols = dict(reference)
    cols['vertical_to_lateral'] = sweep.vertical_to_lateral(cols)
    xs, ys, z, note = sweep.slice_2d(study, cols['apex_dy_m'], 'omega_c', 'L', {})
    assert z.shape == (3, 2) and note == 'max over gamma_max'
    grid = cols['apex_dy_m'].reshape(3, 2, 2)  # L x gamma_max x omega_c
    assert np.array_equal(z, grid.max(axis=1))
    xs, ys, z, note = sweep.slice_2d(study, cols['apex_dy_m'], 'L', 'gamma_max',
                                     {'omega_c': 1400 * DEG})
    assert np.array_equal(z, grid[:, :, 0].T) and note == 'omega_c = 1500 deg/s'
    paths = sweep.plot_contours(study, cols, tmp_path, 'omega_c', 'L')
    assert [p.read_bytes()[:4] for p in paths] == [b'\x89PNG'] * 4


def test_range_values_are_clean_decimals():
    assert parse_vary('L=0.1:0.2:0.05').values == (0.1, 0.15, 0.2)
    assert parse_vary('c_y=0:0.3:0.1').values == (0.0, 0.1, 0.2, 0.3)
    assert parse_vary('omega_c=70:210:70').values == (70 * DEG, 140 * DEG, 210 * DEG)


def test_parquet_rows_are_in_point_order_for_any_reader(reference, tmp_path):
    run_study(small_study(), tmp_path, LocalExecutor(2))
    table = ds.dataset(tmp_path / engine.RESULTS, format='parquet').to_table()
    assert np.array_equal(table.column('point').to_numpy(), np.arange(12))
    assert np.array_equal(table.column('apex_dy_m').to_numpy(), reference['apex_dy_m'])


def test_vary_converts_degrees_and_lists_presets():
    axis = parse_vary('omega_c=70:210:70')
    assert axis.values == pytest.approx((70 * DEG, 140 * DEG, 210 * DEG))
    assert parse_vary('motor=50:1,100:1').values == ('50:1', '100:1')
    assert parse_vary('C_x=0.05').values == (0.05,)
    assert parse_vary('ω_C=100').name == 'omega_c' and parse_vary('Kp=1:2:1').name == 'kp'


def pool_workers(main: psutil.Process) -> list[psutil.Process]:
    """The forked pool workers of ``main`` (its children running its own command line)."""
    out = []
    for child in main.children():
        with contextlib.suppress(psutil.Error):
            if child.cmdline() == main.cmdline():
                out.append(child)
    return out


def alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    """Those of ``procs`` still running (a zombie waiting for init to reap it is gone)."""
    out = []
    for p in procs:
        with contextlib.suppress(psutil.Error):
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
    return out


def test_pool_workers_die_with_the_main_process_after_a_sigkill(tmp_path):
    cmd = [sys.executable, '-m', 'trident_sim.studies.sweep', *VARY, '--chunk-size', '1',
           '--workers', '2', '--out', str(tmp_path / 'k'), '--no-plots', '--quiet']
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        main = psutil.Process(proc.pid)
        deadline = time.monotonic() + 120
        workers: list[psutil.Process] = []
        while len(workers) < 2 or not list((tmp_path / 'k').glob('results/part-*')):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, 'the pool did not start'
            workers = pool_workers(main)
            time.sleep(0.05)
    finally:
        proc.kill()
        proc.wait(30)
    deadline = time.monotonic() + 5.0
    while alive(workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = alive(workers)
    for p in left:
        p.kill()
    assert not left, f'pool workers {[p.pid for p in left]} outlived their parent by 5 s'


def start_scheduler(tmp_path: pathlib.Path, procs: list[subprocess.Popen]) -> str:
    """Start a real ``dask scheduler`` on a free 127.0.0.1 port; return its address."""
    info = tmp_path / 'scheduler.json'
    procs.append(subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_scheduler',
                                   '--scheduler-file', str(info), '--host', '127.0.0.1',
                                   '--port', '0', '--dashboard-address', '127.0.0.1:0'],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    deadline = time.monotonic() + 60
    while not (info.is_file() and info.stat().st_size):
        assert time.monotonic() < deadline and procs[0].poll() is None
        time.sleep(0.05)
    return json.loads(info.read_text())['address']


def start_workers(address: str, n: int, procs: list[subprocess.Popen]) -> None:
    """Start ``dask worker --nworkers n`` on ``address`` and wait until all have joined."""
    procs.append(subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_worker',
                                   address, '--nworkers', str(n), '--nthreads', '1',
                                   '--no-dashboard', '--host', '127.0.0.1'],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    import distributed

    with distributed.Client(address, timeout=30) as client:
        client.wait_for_workers(n, timeout=120)


@pytest.fixture
def dask_processes(tmp_path):
    """Started processes (scheduler first), killed afterwards."""
    procs: list[subprocess.Popen] = []
    try:
        yield procs
    finally:
        for proc in reversed(procs):
            proc.kill()
            proc.wait(30)


@pytest.fixture
def dask_scheduler(tmp_path, dask_processes):
    """A real ``dask scheduler`` and one ``dask worker`` process on localhost."""
    address = start_scheduler(tmp_path, dask_processes)
    start_workers(address, 1, dask_processes)
    return address, dask_processes[0]


def test_a_separate_scheduler_and_workers_write_the_bytes_of_local_processes(
        tmp_path, dask_processes, capsys):
    address = start_scheduler(tmp_path, dask_processes)
    start_workers(address, 2, dask_processes)
    local, dask = tmp_path / 'local', tmp_path / 'dask'
    flags = [*VARY, '--chunk-size', '2', '--no-plots', '--quiet', '--csv', 'yes']
    assert sweep.main([*flags, '--workers', '2', '--out', str(local)]) == 0
    assert sweep.main([*flags, '--cluster', address, '--out', str(dask)]) == 0
    out = capsys.readouterr().out
    link = next(line.split(': ', 1)[1] for line in out.splitlines()
                if line.startswith('Dask dashboard: '))
    assert link.startswith('http://127.0.0.1:') and link.endswith('/status')
    with urllib.request.urlopen(link, timeout=30) as page:  # served: bokeh is installed
        assert page.status == 200 and b'Dask' in page.read()
    names = sorted(p.relative_to(local) for p in local.rglob('*') if p.is_file())
    assert len(names) == 8  # 6 parts, the metadata, the CSV
    assert names == sorted(p.relative_to(dask) for p in dask.rglob('*') if p.is_file())
    for name in names:
        assert (local / name).read_bytes() == (dask / name).read_bytes(), name


def test_a_scheduler_without_workers_is_waited_for_then_refused(tmp_path, dask_processes,
                                                                 capsys):
    address = start_scheduler(tmp_path, dask_processes)
    out = tmp_path / 'none'
    assert sweep.main([*VARY, '--cluster', address, '--worker-timeout', '2', '--out',
                       str(out), '--quiet']) == 1
    cap = capsys.readouterr()
    assert f'waiting for workers on {address} (up to 2 s): start them with dask worker ' \
        f'{address} --nthreads 1' in cap.out
    assert f'sweep: no worker joined the Dask scheduler {address} in 2 s' in cap.err
    assert not out.exists()


def test_the_dask_window_keeps_two_chunks_per_worker_in_flight(reference, tmp_path):
    made, finished, most = [0], [0], [0]
    study = small_study(chunk_size=1)

    def make(i: int) -> engine.Chunk:
        made[0] += 1
        most[0] = max(most[0], made[0] - finished[0])
        return study.chunk(i)

    def done(res: engine.ChunkResult) -> None:
        finished[0] += 1
    with engine.DaskExecutor('local:2') as ex:
        ex.run(make, range(study.n_chunks), done)
    assert finished[0] == 12 and most[0] == 4


def test_a_lost_scheduler_stops_the_study_and_resume_finishes_it(reference, tmp_path,
                                                                  dask_scheduler):
    address, scheduler = dask_scheduler
    out = tmp_path / 'study'

    def lose_the_scheduler(res: engine.ChunkResult) -> None:
        if scheduler.poll() is None:
            scheduler.kill()
            scheduler.wait(30)
    with pytest.raises(engine.StudyError, match='lost the Dask scheduler|cannot reach'):
        sweep.run(small_study(chunk_size=1), out, cluster=address,
                  on_chunk=lose_the_scheduler)
    have = len(engine.done_chunks(out, engine.stored_study(out)))
    assert 1 <= have < 12
    report = sweep.run(engine.stored_study(out), out, workers=2, resume=True)
    assert (report.computed, report.skipped) == (12 - have, have)
    assert_same_bits(rows(out), reference)


def test_a_lost_scheduler_is_one_line_not_a_traceback(tmp_path, dask_scheduler):
    address, scheduler = dask_scheduler
    out = tmp_path / 'lost'
    cmd = [sys.executable, '-m', 'trident_sim.studies.sweep', *VARY, '--chunk-size', '1',
           '--cluster', address, '--out', str(out), '--no-plots', '--quiet']
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob('results/part-*')):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, 'no chunk was written'
            time.sleep(0.05)
        scheduler.kill()
        scheduler.wait(30)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'sweep: lost the Dask scheduler {address}') \
        and lines[0].endswith('the chunks done so far are kept: --resume'), err
