from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from trident_common.pulse import Pulse
from trident_sim.model import simulate_jump
from trident_sim.params import RobotParams
from trident_sim.studies import jump, optimize, sweep
from trident_sim.studies.engine import LocalExecutor

DEG = math.pi / 180


def test_sweep_cli_writes_documented_csv_and_four_contour_pngs(tmp_path, capsys):
    rc = sweep.main(['--gamma-min', '40', '--gamma-max', '90', '--gamma-step', '25',
                     '--omega-min', '500', '--omega-max', '2000', '--omega-step', '500',
                     '--workers', '2', '--out', str(tmp_path), '--quiet'])
    assert rc == 0
    data = sweep.read_csv(tmp_path / 'sweep.csv')
    assert tuple(data) == sweep.COLUMNS
    assert len(data['gamma_max_rad']) == 3 * 4
    assert data['gamma_max_rad'][:4] == pytest.approx([40 * DEG] * 4)
    assert data['omega_c_rad_s'][:4] == pytest.approx(np.array([500, 1000, 1500, 2000]) * DEG)
    # Every CSV point equals an independent single-jump simulation of the same pulse.
    for k in (0, 7, 11):
        r = simulate_jump(RobotParams(), Pulse(data['gamma_max_rad'][k],
                                               data['omega_c_rad_s'][k], 900 * DEG),
                          rtol=1e-6, atol=1e-9)
        assert data['apex_dy_m'][k] == pytest.approx(r.apex_dy, abs=1e-5)
        assert data['apex_dx_m'][k] == pytest.approx(r.apex_dx, abs=1e-5)
    ratio = data['apex_dy_m'] / np.abs(data['apex_dx_m'])
    assert data['vertical_to_lateral'] == pytest.approx(ratio)
    for name in ('apex_dy', 'apex_dx', 'efficiency', 'vertical_to_lateral'):
        png = tmp_path / f'sweep_{name}.png'
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'largest rise' in capsys.readouterr().out


def test_sweep_cli_rejects_bad_ranges_with_a_message(tmp_path, capsys):
    assert sweep.main(['--gamma-step', '0', '--out', str(tmp_path)]) == 2
    assert 'step' in capsys.readouterr().err
    assert sweep.main(['--omega-e', '-5', '--out', str(tmp_path)]) == 2
    assert 'omega-e' in capsys.readouterr().err
    assert sweep.main(['--kp', '-1', '--out', str(tmp_path)]) == 2
    assert 'kp = ' in capsys.readouterr().err


def test_jump_cli_prints_summary_and_writes_plots(tmp_path, capsys):
    shape, path = tmp_path / 's.png', tmp_path / 'p.png'
    assert jump.main(['--gamma-max', '50', '--omega-c', '-2000', '--plot-shape', str(shape),
                      '--plot-path', str(path)]) == 0
    out = capsys.readouterr().out
    assert 'apex rise dy' in out and 'efficiency' in out
    dx = float(out.split('apex lateral dx')[1].split()[0])
    assert dx > 5.0  # negative omega_C jumps right
    assert shape.stat().st_size > 1000 and path.stat().st_size > 1000
    assert jump.main(['--omega-e', '0']) == 2
    assert 'omega_e' in capsys.readouterr().err


def test_optimize_improves_on_its_start_within_bounds(capsys):
    p = RobotParams()
    start = optimize.apex_rise(p, np.array(optimize.PAPER['75:1']), 1e-5)
    d = optimize.optimize_motor(p, '75:1', 'paper', max_evals=25, rtol=1e-5)
    b = optimize.bounds(p)
    assert d.apex_dy >= start > 0.05
    assert np.all(np.array(d.x) >= b[:, 0]) and np.all(np.array(d.x) <= b[:, 1])
    text = optimize.table([d], {'75:1': start})
    assert '75:1' in text and 'dy [mm]' in text


def test_optimize_restarts_run_in_parallel_with_the_same_result_as_in_sequence(capsys,
                                                                             tmp_path):
    p = RobotParams()
    tasks = optimize.restarts(p, ['75:1'], 'paper', 3, seed=2, max_evals=8, rtol=1e-5)
    assert tasks[0].x0 is None and len({t.x0 for t in tasks}) == 3
    b = optimize.bounds(p)
    assert np.all(np.array(tasks[2].x0) >= b[:, 0]) and np.all(np.array(tasks[2].x0) <= b[:, 1])
    one = optimize.optimize_parallel(tasks, LocalExecutor(1))
    two = optimize.optimize_parallel(tasks, LocalExecutor(2))
    assert one == two and [d.evaluations for d in one] == [8, 8, 8]
    best = optimize.best_per_motor(one)
    assert len(best) == 1 and best[0].apex_dy == max(d.apex_dy for d in one)
    assert optimize.main(['--restarts', '2', '--max-evals', '4', '--rtol', '1e-4',
                          '--workers', '2', '--out', str(tmp_path), '--quiet']) == 0
    out = capsys.readouterr().out
    assert 'best of 2 searches' in out
    # 4 jumps cannot converge in 6 dimensions (the first simplex alone takes 7): said so
    assert '75:1: stopped at --max-evals 4 without converging' in out
    with open(tmp_path / 'optimize.csv', newline='') as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == optimize.CSV_COLUMNS and len(rows) == 2
    assert [int(r['converged']) for r in rows] == [0, 0]
    assert sum(int(r['best']) for r in rows) == 1
    best = next(r for r in rows if r['best'] == '1')
    assert float(best['apex_dy_m']) == max(float(r['apex_dy_m']) for r in rows)
    assert float(best['L_m']) == optimize.best_per_motor(
        optimize.optimize_parallel(optimize.restarts(p, ['75:1'], 'paper', 2, 1, 4, 1e-4),
                                   LocalExecutor(1)))[0].x[0]


@pytest.mark.parametrize(('flag', 'value'), [('--restarts', '0'), ('--max-evals', '0'),
                                             ('--max-evals', '-1'), ('--workers', '0')])
def test_optimize_refuses_non_positive_counts(flag, value, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        optimize.main([flag, value, '--out', str(tmp_path)])
    assert exc.value.code == 2
    assert f'argument {flag}: {value}: must be >= 1' in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_optimize_shows_progress_and_says_when_it_converged(tmp_path, capsys):
    assert optimize.main(['--max-evals', '150', '--rtol', '1e-4', '--workers', '1',
                          '--out', str(tmp_path)]) == 0
    cap = capsys.readouterr()
    assert '150/150 evaluations' in cap.err
    rows = list(csv.DictReader(open(tmp_path / 'optimize.csv', newline='')))
    converged = rows[0]['converged'] == '1'
    assert int(rows[0]['evaluations']) <= 150
    assert ('stopped at --max-evals 150 without converging' in cap.out) != converged
    assert optimize.main(['--max-evals', '3', '--out', str(tmp_path), '--quiet']) == 2
    assert f'optimize: --out {tmp_path} is not empty' in capsys.readouterr().err
