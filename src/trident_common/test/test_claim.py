"""Backend claims and the check that settles who owns a namespace (pure; no ROS).

docs/contract.md#one-backend-per-namespace
"""
from __future__ import annotations

import json

import pytest

from trident_common.claim import (
    NAME_GRACE,
    Action,
    BackendClaim,
    ClaimCheck,
    ClaimError,
    check_token,
    new_token,
    yields,
)

WHERE = '/r1/trident/enable on ROS_DOMAIN_ID=7'
WINDOW = 4.0  # [s]


def claim(token: str, started: float, pid: int = 42, host: str = 'lab1') -> BackendClaim:
    return BackendClaim(token, '/r1/sim_node', host, pid, started)


def settled_check(own: BackendClaim) -> ClaimCheck:
    check = ClaimCheck(own.token, WHERE, WINDOW, started=100.0)
    check.add(own)
    assert [f.action for f in check.findings(100.0 + WINDOW, servers=1)] == [Action.READY]
    return check


def test_a_claim_round_trips_through_its_json_text():
    c = BackendClaim.here(new_token(), '/r1/sim_node')
    assert BackendClaim.from_json(c.to_json()) == c
    assert c.pid > 0 and c.host and c.started > 1.6e9


@pytest.mark.parametrize('text, problem', [
    ('not json', 'is not JSON'),
    ('[1, 2]', 'is not a JSON object'),
    (json.dumps({'token': 'a', 'node': '/n', 'host': 'h', 'pid': '12', 'started': 1.0}),
     "field 'pid' missing or not int"),
    (json.dumps({'token': 'a', 'node': '/n', 'host': 'h', 'pid': 1}),
     "field 'started' missing or not a number"),
    (json.dumps({'token': 'a b', 'node': '/n', 'host': 'h', 'pid': 1, 'started': 1.0}),
     "backend token 'a b'"),
])
def test_a_bad_claim_is_refused_naming_the_problem(text, problem):
    with pytest.raises(ClaimError, match=problem):
        BackendClaim.from_json(text)


def test_tokens_are_checked_and_fresh_ones_differ():
    assert check_token(new_token()) != check_token(new_token())
    for bad in ('', 'x' * 65, 'a/b', "a'b"):
        with pytest.raises(ClaimError, match='use 1 to 64 letters'):
            check_token(bad)


def test_the_newer_claim_yields_and_a_tie_is_broken_by_token():
    old, new = claim('bbb', 10.0), claim('aaa', 11.0)
    assert yields(new, old) and not yields(old, new)
    a, b = claim('aaa', 10.0), claim('bbb', 10.0)
    assert yields(b, a) and not yields(a, b)  # exactly one of two yields


def test_the_check_waits_for_our_claim_and_the_window_then_is_ready():
    own = claim('ours', 1000.0)
    check = ClaimCheck(own.token, WHERE, WINDOW, started=100.0)
    assert check.findings(101.0, servers=1) == []  # our server, but no claim yet
    check.add(own)
    assert check.findings(103.9, servers=1) == []  # our claim: not mistaken for another's
    assert check.findings(104.0, servers=0) == []  # our server not seen yet
    ready = check.findings(104.0, servers=1)
    assert [f.action for f in ready] == [Action.READY] and check.settled
    assert check.findings(200.0, servers=1) == []  # nothing more to report


def test_another_backend_during_the_check_refuses_the_start_naming_it():
    check = ClaimCheck('ours', WHERE, WINDOW, started=100.0)
    check.add(claim('theirs', 1.0e9, pid=4242, host='lab2'))
    busy = check.findings(100.1, servers=1)
    assert [f.action for f in busy] == [Action.BUSY]
    assert busy[0].text.startswith('another Trident backend (/r1/sim_node on host lab2, pid '
                                   '4242, started 2001-09-09 01:46:40 UTC) already serves '
                                   f'{WHERE}')
    # a second server without a claim (a backend that publishes none) refuses it too, once
    # its claim has had NAME_GRACE to arrive (the claim would name it)
    unclaimed = ClaimCheck('ours', WHERE, WINDOW, started=100.0)
    unclaimed.add(claim('ours', 5.0))
    assert unclaimed.findings(104.0, servers=2) == []
    assert unclaimed.findings(104.0 + 0.9 * NAME_GRACE, servers=2) == []
    busy = unclaimed.findings(104.0 + NAME_GRACE, servers=2)
    assert [f.action for f in busy] == [Action.BUSY]
    assert busy[0].text.startswith(f'another Trident backend already serves {WHERE}')
    # ... and its claim, arriving within the grace, is named
    late = ClaimCheck('ours', WHERE, WINDOW, started=100.0)
    late.add(claim('ours', 5.0))
    assert late.findings(101.0, servers=2) == []
    late.add(claim('theirs', 1.0e9, pid=4242, host='lab2'))
    assert 'host lab2, pid 4242' in late.findings(101.5, servers=2)[0].text


def test_after_the_check_an_older_claim_makes_ours_yield_a_newer_one_is_warned_about():
    own = claim('ours', 1000.0)
    check = settled_check(own)
    check.add(claim('newer', 1001.0, pid=7, host='lab2'))
    check.add(claim('older', 999.0, pid=8, host='lab3'))
    found = check.findings(110.0, servers=3)
    assert [f.action for f in found] == [Action.YIELD, Action.WARN]  # oldest first
    assert 'lab3, pid 8' in found[0].text and 'ours is the newer and yields' in found[0].text
    assert 'lab2, pid 7' in found[1].text and 'this one keeps running' in found[1].text
    assert check.findings(111.0, servers=3) == []  # each reported once


def test_after_the_check_a_second_server_without_a_claim_is_warned_about_once():
    check = settled_check(claim('ours', 1000.0))
    warn = check.findings(110.0, servers=2)
    assert [f.action for f in warn] == [Action.WARN] and 'no claim (yet)' in warn[0].text
    assert check.findings(110.1, servers=2) == []
    assert check.findings(111.0, servers=1) == []  # gone; a new one is reported again
    assert [f.action for f in check.findings(112.0, servers=2)] == [Action.WARN]
