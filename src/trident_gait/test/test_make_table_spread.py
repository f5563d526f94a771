"""make_table --spread: the uncertainty study's spread as the table's dx_std/dy_std."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from trident_gait.displacement import load_table
from trident_gait.tools import make_table
from trident_sim.studies import uncertainty

DEG = math.pi / 180


@pytest.fixture(scope='module')
def study_dir(tmp_path_factory):
    """A 4-sample Monte Carlo study on a 2 x 2 design grid (8 short jumps)."""
    out = tmp_path_factory.mktemp('mc')
    rc = uncertainty.main(['--vary', 'gamma_max=50,90', '--vary', 'omega_c=1000,2000',
                           '--interval', 'c_y=0.35:0.55', '--interval', 'slip=0:0.03',
                           '--samples', '4', '--workers', '1', '--out', str(out), '--quiet'])
    assert rc == 0
    return out


def test_make_table_adds_the_spread_and_keeps_the_means(study_dir, tmp_path):
    shipped = tmp_path / 'table.yaml'
    grid = {'gamma_max': [50 * DEG, 90 * DEG], 'omega_c': [1000 * DEG, 2000 * DEG],
            'dx': [[-0.05, -0.04], [-0.09, -0.08]], 'dy': [[0.03, 0.01], [0.07, 0.05]]}
    shipped.write_text(yaml.safe_dump({'provisional': False, 'source': 'test', **grid}))
    out = tmp_path / 'with_spread.yaml'
    assert make_table.main(['--means-from', str(shipped), '--spread',
                            str(study_dir / 'uncertainty.csv'), '--out', str(out)]) == 0
    data = yaml.safe_load(out.read_text())
    assert data['dx'] == grid['dx'] and data['dy'] == grid['dy']
    s = uncertainty.read_summary(study_dir / 'uncertainty.csv')
    assert np.array(data['dy_std']) == pytest.approx(s['net_dy_std_m'].reshape(2, 2), abs=1e-6)
    assert np.array(data['dx_std']) == pytest.approx(s['dx_std_m'].reshape(2, 2), abs=1e-6)
    assert load_table(out).dy.shape == (2, 2)  # the gait still reads it
    other = tmp_path / 'other.yaml'
    other.write_text(yaml.safe_dump({**grid, 'gamma_max': [30 * DEG, 90 * DEG]}))
    assert make_table.main(['--means-from', str(other), '--spread',
                            str(study_dir / 'uncertainty.csv'), '--out', str(out)]) == 1
