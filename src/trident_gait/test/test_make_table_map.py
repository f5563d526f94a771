"""make_table --map: the shaped planner's displacement map from an uncertainty study."""
from __future__ import annotations

import math

import numpy as np
import pytest

from trident_gait.displacement_map import Shape, load_map
from trident_gait.tools import make_table
from trident_sim.studies import uncertainty

DEG = math.pi / 180


def test_make_table_map_writes_means_and_spreads_over_gamma_omega_c_and_omega_e(tmp_path):
    study = tmp_path / 'mc'
    assert uncertainty.main(['--vary', 'gamma_max=50,90', '--vary', 'omega_c=1000,2000',
                             '--vary', 'omega_e=600,1200', '--interval', 'c_y=0.35:0.55',
                             '--interval', 'slip=0.002:0.008', '--samples', '3', '--workers',
                             '1', '--out', str(study), '--quiet']) == 0
    out = tmp_path / 'map.yaml'
    assert make_table.main(['--map', '--uncertainty-csv', str(study / 'uncertainty.csv'),
                            '--out', str(out)]) == 0
    m = load_map(out)
    assert m.dx.shape == (2, 2, 2)
    s = uncertainty.read_summary(study / 'uncertainty.csv')
    for row in range(len(s['gamma_max_rad'])):
        shape = Shape(s['gamma_max_rad'][row], s['omega_c_rad_s'][row], s['omega_e_rad_s'][row])
        pred = m.predict(shape)
        assert pred.mean.dx == pytest.approx(s['dx_mean_m'][row], abs=2e-6)
        assert pred.mean.dy == pytest.approx(s['net_dy_mean_m'][row], abs=2e-6)
        assert pred.spread.dy == pytest.approx(s['net_dy_std_m'][row], abs=2e-6)
    assert np.all(m.dy_std > 0)
    assert make_table.main(['--map', '--uncertainty-csv', str(tmp_path / 'none.csv'),
                            '--out', str(out)]) == 1
