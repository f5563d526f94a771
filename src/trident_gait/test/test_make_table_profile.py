"""make_table --params: the displacement table of a robot profile (docs/model.md#profiles)."""
from __future__ import annotations

import numpy as np
import pytest

from trident_gait.displacement import load_table
from trident_gait.tools import make_table


def test_a_profile_table_is_swept_with_that_profile(tmp_path):
    printed, fitted = tmp_path / 'printed.yaml', tmp_path / 'paper_fit.yaml'
    assert make_table.main(['--out', str(printed)]) == 0
    assert make_table.main(['--params', 'paper_fit', '--out', str(fitted)]) == 0
    a, b = load_table(printed), load_table(fitted)
    assert np.shape(a.dy) == np.shape(b.dy)
    # paper_fit's larger C_y and its slip: a shorter net step at every pulse that climbs
    climbs = np.asarray(a.dy) > 0.01
    assert climbs.any() and np.all(np.asarray(b.dy)[climbs] < np.asarray(a.dy)[climbs])
    assert '--params paper_fit' in fitted.read_text()  # the source line says how it was made


def test_params_is_refused_where_no_sweep_is_run(tmp_path, capsys):
    with pytest.raises(SystemExit):
        make_table.main(['--params', 'paper_fit', '--map', '--out', str(tmp_path / 'm.yaml')])
    assert '--params applies to the sweep' in capsys.readouterr().err
