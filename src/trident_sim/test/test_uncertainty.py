"""Monte Carlo study: sampling, per-design-point statistics, CLI and the table's spread."""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest
import yaml

from trident_common.pulse import Pulse
from trident_sim.model import simulate_jump
from trident_sim.params import ParamError, RobotParams
from trident_sim.studies import engine, uncertainty
from trident_sim.studies.space import DEG, SpecError

DESIGN = ['--vary', 'gamma_max=50,90', '--vary', 'omega_c=1000,2000']
UNCERTAIN = ['--interval', 'c_y=0.35:0.55', '--interval', 'slip=0:0.03']


@pytest.fixture(scope='module')
def study_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp('mc')
    rc = uncertainty.main([*DESIGN, *UNCERTAIN, '--samples', '5', '--seed', '3',
                           '--workers', '2', '--out', str(out), '--quiet'])
    assert rc == 0
    return out


def test_summary_is_the_statistics_of_the_sampled_jumps(study_dir):
    study, table = engine.load_results(study_dir)
    rows = engine.columns(table)
    s = uncertainty.read_summary(study_dir / 'uncertainty.csv')
    assert study.n_points == 5 * 4 and len(s['gamma_max_rad']) == 4
    dy = rows['apex_dy_m'].reshape(5, 4)
    assert s['dy_mean_m'] == pytest.approx(dy.mean(axis=0))
    assert s['dy_std_m'] == pytest.approx(dy.std(axis=0, ddof=1))
    assert np.all(s['dy_p05_m'] <= s['dy_mean_m']) and np.all(s['dy_mean_m'] <= s['dy_p95_m'])
    assert np.all(s['dy_std_m'] > 1e-4)  # c_y changes the rise
    net = rows['net_dy_m'].reshape(5, 4)
    assert s['p_rise_above_slip'] == pytest.approx((net > 0).mean(axis=0))
    # the slowest-rising design point slips more than it rises in some samples only
    assert 0.0 < s['p_rise_above_slip'].min() <= 1.0
    # each sampled row is the real model's jump for that sample's parameters
    k = 6  # sample 1, design point 2 (90 deg, 1000 deg/s)
    sample = study.samples[1]
    assert rows['c_y_N'][k] == sample['c_y'] and 0.35 <= sample['c_y'] <= 0.55
    one = simulate_jump(replace(RobotParams(), **sample), Pulse(90 * DEG, 1000 * DEG, 900 * DEG),
                        rtol=1e-6, atol=1e-9)
    assert rows['apex_dy_m'][k] == pytest.approx(one.apex_dy, abs=1e-5)
    assert rows['net_dy_m'][k] == pytest.approx(one.apex_dy - sample['slip'], abs=1e-5)


def test_resume_of_a_finished_study_computes_nothing(study_dir, capsys):
    before = (study_dir / 'uncertainty.csv').read_bytes()
    assert uncertainty.main(['--resume', str(study_dir), '--quiet']) == 0
    assert 'computed 0 chunks (5 already done)' in capsys.readouterr().out
    assert (study_dir / 'uncertainty.csv').read_bytes() == before


def test_calibration_samples_follow_estimate_and_covariance(tmp_path):
    cal = tmp_path / 'cal.yaml'
    cov = [[1e-4, 5e-5], [5e-5, 4e-4]]
    cal.write_text(yaml.safe_dump({'calibration': {
        'parameters': ['c_x', 'c_y'], 'estimate': {'c_x': 0.08, 'c_y': 0.45},
        'covariance': cov}}))
    dist = uncertainty.load_calibration(cal)
    draws = dist.sample(RobotParams(), 4000, seed=7)
    x = np.array([[d['c_x'], d['c_y']] for d in draws])
    assert x.mean(axis=0) == pytest.approx([0.08, 0.45], abs=2e-3)
    assert np.cov(x.T) == pytest.approx(np.array(cov), abs=4e-5)
    assert dist.sample(RobotParams(), 3, seed=7) == draws[:3]  # repeatable


@pytest.mark.parametrize(('doc', 'message'), [
    ({'calibration': {'parameters': ['c_q'], 'estimate': [1], 'covariance': [[1]]}},
     "unknown parameter 'c_q'"),
    ({'calibration': {'parameters': ['c_x', 'c_y'], 'estimate': [0.1, 0.4],
                      'covariance': [[1, 2], [2, 1]]}}, 'positive semi-definite'),
    ({'calibration': {'parameters': ['c_x'], 'estimate': [0.1, 0.2], 'covariance': [[1]]}},
     'need 1 estimates'),
    ({'robot': {}}, 'no "calibration:" mapping'),
])
def test_bad_calibration_files_are_named(doc, message, tmp_path):
    path = tmp_path / 'cal.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ParamError, match=message):
        uncertainty.load_calibration(path)


def test_bad_uncertainty_flags_are_named(tmp_path, capsys):
    assert uncertainty.main(['--interval', 'gamma_max=10:20', '--out', str(tmp_path)]) == 2
    assert 'only robot parameters' in capsys.readouterr().err
    assert uncertainty.main(['--interval', 'c_x=0.2:0.1', '--out', str(tmp_path)]) == 2
    assert 'empty interval' in capsys.readouterr().err
    assert uncertainty.main(['--out', str(tmp_path)]) == 2
    assert 'no uncertain parameter' in capsys.readouterr().err
    with pytest.raises(SpecError, match='out of range'):
        uncertainty.parse_interval('L=10:20')
    assert math.isclose(uncertainty.parse_interval('alpha=10:30')[2], 30 * DEG)


def test_uncertainty_refuses_a_non_empty_out_and_a_resume_with_other_samples(study_dir,
                                                                             capsys):
    before = sorted(p.name for p in (study_dir / engine.RESULTS).iterdir())
    assert uncertainty.main([*DESIGN, *UNCERTAIN, '--samples', '5', '--out', str(study_dir),
                             '--quiet']) == 1
    assert f'uncertainty: --out {study_dir} is not empty' in capsys.readouterr().err
    assert uncertainty.main(['--resume', str(study_dir), *DESIGN, *UNCERTAIN, '--samples', '6',
                             '--seed', '3', '--quiet']) == 2
    assert f'uncertainty: {study_dir} holds another study: Monte Carlo samples: stored 5, ' \
        'flags 6 (resume it with --resume alone' in capsys.readouterr().err
    assert uncertainty.main(['--resume', str(study_dir), *DESIGN, *UNCERTAIN, '--samples', '5',
                             '--seed', '4', '--quiet']) == 2
    assert 'Monte Carlo samples: stored 5, flags 5 (other draws)' in capsys.readouterr().err
    assert sorted(p.name for p in (study_dir / engine.RESULTS).iterdir()) == before
