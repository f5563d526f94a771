"""``reproduce``: a quick subset regenerated and compared with docs/reproduction/claims.csv."""
from __future__ import annotations

import math
import pathlib

import pytest

from trident_sim.params import ParamError, load_params
from trident_sim.studies import reproduce as rp

COMMITTED = pathlib.Path(__file__).resolve().parents[3] / 'docs' / 'reproduction'
QUICK = ('apex_rise_peak', 'net_rise_vertical_step', 'efficiency_peak', 'design_optimum_75')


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
