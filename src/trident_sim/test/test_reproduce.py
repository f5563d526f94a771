"""``reproduce``: a quick subset regenerated and compared with docs/reproduction/claims.csv."""
from __future__ import annotations

import math
import pathlib

import pytest

from trident_sim.params import ParamError, load_params
from trident_sim.studies import reproduce as rp
from trident_sim.studies.optimize import Design

COMMITTED = pathlib.Path(__file__).resolve().parents[3] / 'docs' / 'reproduction'
QUICK = ('apex_rise_peak', 'net_rise_vertical_step', 'efficiency_peak', 'design_optimum_75',
         'lateral_underprediction')


def test_a_quick_subset_matches_the_committed_claims(tmp_path):
    out = tmp_path / 'rep'
    assert rp.main(['--out', str(out), '--only', ','.join(QUICK)]) == 0
    fresh = {r['id']: r for r in rp.read_csv(out / 'claims.csv')}
    committed = {r['id']: r for r in rp.read_csv(COMMITTED / 'claims.csv')}
    assert set(QUICK) <= set(committed) and set(fresh) == set(QUICK)
    for cid in QUICK:
        for col in ('paper', 'printed_value', 'paper_fit_value'):
            assert float(fresh[cid][col]) == pytest.approx(float(committed[cid][col]),
                                                           rel=1e-3), (cid, col)
        for col in ('printed_verdict', 'paper_fit_verdict', 'paper_fit_role'):
            assert fresh[cid][col] == committed[cid][col], (cid, col)
    report = (out / 'report.md').read_text()
    assert '| claim | paper | printed | paper_fit |' in report and '![claims.png]' in report
    assert (out / 'claims.png').stat().st_size > 0
    committed_report = (COMMITTED / 'report.md').read_text()
    for cid in committed:
        assert cid in committed_report


def test_every_claim_has_its_place_in_the_paper_and_the_issue_figures():
    claims = {c.id: c for c in rp.load_claims()}
    assert all(c.place.startswith('paper') for c in claims.values())
    assert claims['apex_rise_peak'].value == 0.047 and claims['apex_rise_peak'].sd == 0.005
    assert claims['climb_speed_1_3hz'].role == 'predict'
    assert claims['climb_speed_1_3hz'].pulse.rest_time == pytest.approx(
        1 / 1.3 - math.radians(90) / math.radians(1000) - math.radians(90) / math.radians(500))
    # The printed robot's peak: the issue's figures (apex 68.4 mm, efficiency 34.1%).
    res = {r.claim.id: r for r in rp.reproduce(['printed'], only=['apex_rise_peak',
                                                                  'efficiency_peak'])}
    assert res['apex_rise_peak'].values['printed'] == pytest.approx(0.0684, abs=2e-4)
    assert res['efficiency_peak'].values['printed'] == pytest.approx(0.341, abs=2e-3)


def test_profiles_are_names_for_params_and_an_unknown_one_is_named():
    fit = load_params('paper_fit')
    assert fit != load_params(None) and load_params('printed') == load_params(None)
    with pytest.raises(ParamError, match="robot profile 'paper_fitt' unknown"):
        load_params('paper_fitt')
    assert rp.main(['--out', 'unused', '--only', 'no_such_claim']) == 1


def test_lateral_underprediction_is_the_profile_against_the_printed_model():
    res = rp.reproduce(['printed', 'paper_fit'], only=['lateral_underprediction'])[0]
    assert res.values['printed'] == 0.0  # the paper's model against itself
    assert res.claim.value == pytest.approx(0.0125) and res.claim.sd == pytest.approx(0.0025)
    assert res.how('paper_fit') == 'predicted' and math.isfinite(res.values['paper_fit'])


def test_the_report_tables_the_design_optimisation_per_motor():
    claims = {c.id: c for c in rp.load_claims()}
    # a short search from the paper's vector keeps at least the vector's own apex rise
    found = rp.optimum(claims['reoptimised_75'], load_params(None), max_evals=20)
    start = rp.design_value(claims['design_optimum_75'], load_params(None))
    assert found.motor == '75:1' and found.apex_dy >= start - 1e-4
    design = Design('75:1', (0.204, 2.376, 25.24, 18.34, 1.59, 0.039), 0.2196, 300, False)
    results = [rp.ClaimResult(claims['design_optimum_75'], {'printed': 0.1785}),
               rp.ClaimResult(claims['reoptimised_75'], {'printed': 0.2196}, design)]
    lines = rp.optimisation_table(results)
    row = next(line for line in lines if line.startswith('| 75:1 |'))
    assert '182 mm, 140°, 1580/900 °/s' in row and '122.0 mm' in row and '178.5 mm' in row
    assert '204 mm, 136°' in row and '219.6 mm (budget spent, not converged)' in row
