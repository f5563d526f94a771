"""calibrate from a table of per-operating-point means +- sd (docs/calibration.md#tables-of-means).

The tables are made by the model with known altered parameters (summary.synthetic_rows: each
mean the model's value plus a draw within its standard error), as a paper or a lab notebook
reports its trials.
"""
from __future__ import annotations

from dataclasses import replace
import math

from calibration_data import BASE, DEG
import numpy as np
import pytest

from trident_common.pulse import Pulse
from trident_sim.params import ParamError, load_params
from trident_sim.studies import calibrate as cli
from trident_sim.studies.recordings import RecordingError
from trident_sim.studies.summary import (
    TableRow,
    calibrate_table,
    read_table,
    synthetic_rows,
    table_metrics,
    write_table,
)

TABLE_TRUTH = replace(BASE, c_y=0.60, slip=0.006)
VERTICAL = Pulse(90 * DEG, 1000 * DEG, 500 * DEG, 0.3)
LATERAL = Pulse(50 * DEG, 2000 * DEG, 900 * DEG, 0.3)
MID = Pulse(70 * DEG, 1500 * DEG, 700 * DEG, 0.3)
SPEC = [(VERTICAL, 'apex_dy', 0.004, 10, 'fit'), (LATERAL, 'apex_dy', 0.002, 10, 'fit'),
        (MID, 'apex_dy', 0.003, 10, 'fit'), (VERTICAL, 'net_dy', 0.004, 10, 'fit'),
        (MID, 'net_dy', 0.003, 10, 'fit'), (VERTICAL, 'efficiency', 0.03, 10, 'fit'),
        (LATERAL, 'apex_dx', 0.002, 10, 'predict')]


@pytest.fixture(scope='module')
def table(tmp_path_factory):
    rows = synthetic_rows(TABLE_TRUTH, SPEC, np.random.default_rng(4))
    path = tmp_path_factory.mktemp('table') / 'means.csv'
    write_table(path, [replace(r, source='synthetic, Table 1') for r in rows])
    return path


def test_a_table_of_means_is_fitted_weighted_by_its_standard_errors(table):
    rows = read_table(table)
    assert len(rows) == 7 and rows[0].source == 'synthetic, Table 1'
    cal = calibrate_table(BASE, rows, ('c_y', 'slip'))
    truth = {'c_y': TABLE_TRUTH.c_y, 'slip': TABLE_TRUTH.slip}
    for k, name in enumerate(cal.names):
        lo, hi = cal.ci95[k]
        assert lo <= truth[name] <= hi, (name, cal.estimate[k], lo, hi)
        # the slip is the difference of two means of 1.3 mm standard error, 4 dof
        assert hi - lo < {'c_y': 0.3, 'slip': 1.5}[name] * truth[name], (name, lo, hi)
    assert cal.n_residuals == 6  # the predicted row is not in the fit
    assert cal.not_identifiable == [] and cal.warnings == []
    assert cal.correlation.shape == (2, 2) and abs(cal.correlation[0, 1]) < 0.95
    # Every fitted row ends within 3 standard errors; the held-out one is predicted.
    for r, a in zip(rows, cal.after, strict=True):
        if r.role == 'fit':
            assert abs(a - r.mean) < 3 * r.se, (r.describe(), a, r.mean)
    assert abs(cal.after[6] - rows[6].mean) < 3 * rows[6].se
    # The weights are the standard errors: on means the model meets exactly (chi-square 0,
    # no widening), 100 times the trials make the intervals 10 times narrower.
    fit_rows = [r for r in rows if r.role == 'fit']
    exact = [replace(r, mean=float(v)) for r, v in zip(
        fit_rows, table_metrics([TABLE_TRUTH], fit_rows, rtol=1e-8, atol=1e-11)[0],
        strict=True)]
    few = calibrate_table(BASE, exact, ('c_y', 'slip'))
    many = calibrate_table(BASE, [replace(r, n=100 * r.n) for r in exact], ('c_y', 'slip'))
    ratio = np.diff(few.ci95, axis=1).ravel() / np.diff(many.ci95, axis=1).ravel()
    assert np.all((ratio > 8) & (ratio < 12)), ratio


def test_what_the_table_cannot_determine_is_flagged(table):
    # Only lateral rows: no jump reaches the joint stop, its stiffness is not identifiable.
    rows = [r for r in read_table(table) if r.pulse.gamma_max < 60 * DEG]
    lateral = rows + [replace(rows[0], metric='apex_dy', mean=rows[0].mean + 1e-4)]
    cal = calibrate_table(BASE, lateral, ('c_y', 'stop_stiffness'))
    assert 'stop_stiffness' in cal.not_identifiable
    assert math.isinf(cal.std[cal.names.index('stop_stiffness')])
    # One apex rise, measured twice, cannot separate two drags: only a combination shows.
    apex = read_table(table)[0]
    twice = [apex, replace(apex, mean=apex.mean + 1e-4, label='again')]
    pair = calibrate_table(BASE, twice, ('c_y', 'c_x'))
    assert any('c_y and c_x are not separately identifiable' in w for w in pair.warnings), \
        pair.warnings
    assert set(pair.not_identifiable) == {'c_y', 'c_x'}


def test_the_cli_fits_a_table_and_writes_an_overlay_the_studies_load(table, tmp_path, capsys):
    out = tmp_path / 'cal'
    assert cli.main(['--table', str(table), '--fit', 'c_y,slip', '--out', str(out)]) == 0
    report = (out / 'report.txt').read_text()
    assert '6 rows fitted, 1 predicted' in report and '95% CI' in report
    assert 'apex_dx at 50 deg' in report and 'predict' in report
    assert (out / 'rows.csv').read_text().count('\n') == 8
    fitted = load_params(str(out / cli.OVERLAY_NAME))
    assert fitted.c_y == pytest.approx(TABLE_TRUTH.c_y, rel=0.05)
    assert f'calibrated from {table} on' in (out / cli.OVERLAY_NAME).read_text()
    assert 'wrote' in capsys.readouterr().out


@pytest.mark.parametrize(('edit', 'message'), [
    (lambda t: t.replace('metric,', 'quantity,'), 'header lacks metric'),
    (lambda t: t.replace(',apex_dy,', ',apex_height,', 1), "unknown metric 'apex_height'"),
    (lambda t: t.replace(',10,fit', ',0,fit', 1), 'n = 0: must be an integer >= 1'),
    (lambda t: t.replace(',fit,', ',guess,', 1), "role 'guess'"),
])
def test_a_bad_table_names_the_line_and_the_problem(table, tmp_path, capsys, edit, message):
    bad = tmp_path / 'bad.csv'
    bad.write_text(edit(table.read_text()))
    with pytest.raises(RecordingError, match=message):
        read_table(bad)
    out = tmp_path / 'out'
    assert cli.main(['--table', str(bad), '--fit', 'c_y', '--out', str(out)]) == 1
    assert str(bad) in capsys.readouterr().err and not out.exists()


def test_bad_sd_missing_table_and_too_many_parameters_are_refused(table, tmp_path):
    text = table.read_text().splitlines()
    cells = text[2].split(',')
    cells[6] = '0.0'  # sd
    (tmp_path / 'sd.csv').write_text('\n'.join(text[:2] + [','.join(cells)]) + '\n')
    with pytest.raises(RecordingError, match=r'sd\.csv:3: sd = 0.0: must be > 0'):
        read_table(tmp_path / 'sd.csv')
    with pytest.raises(RecordingError, match='no such table'):
        read_table(tmp_path / 'absent.csv')
    one = [r for r in read_table(table)][:1]
    with pytest.raises(ParamError, match='1 fitted rows for 2 parameters'):
        calibrate_table(BASE, one, ('c_y', 'slip'))


def test_the_climbing_metrics_follow_simulate_climb():
    # Continuous climbing at 1.3 Hz in the vertical regime, alternating, from hanging rest.
    from trident_sim.model import simulate_climb

    rest = 1 / 1.3 - VERTICAL.gamma_max / VERTICAL.omega_c - VERTICAL.gamma_max / \
        VERTICAL.omega_e
    p = replace(VERTICAL, rest_time=rest)
    row = TableRow(p, 'climb_speed', 0.0, 0.01, 1)
    speed = table_metrics([BASE], [row], rtol=1e-8, atol=1e-11)[0, 0]
    climb = simulate_climb(BASE, [replace(p, omega_c=s * p.omega_c) for s in (1, -1, 1, -1)])
    assert speed == pytest.approx((climb.series.head[-1, 1] - climb.series.head[0, 1])
                                  / climb.series.t[-1], rel=1e-3)
