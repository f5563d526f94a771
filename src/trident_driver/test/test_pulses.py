from __future__ import annotations

import math

from trident_common.pulse import DISABLED_REASON, Pulse, PulseState
from trident_driver.messages import AbortReason, ErrorCode, Phase
from trident_driver.pulses import PulseQueue

GOOD = Pulse(gamma_max=1.0, omega_c=10.0, omega_e=10.0, rest_time=0.1, id=1)


def states(events):
    return [(e.pulse_id, e.state) for e in events]


def test_valid_pulse_is_queued_and_runs_through_every_phase():
    q = PulseQueue()
    assert q.submit(GOOD).state is PulseState.QUEUED
    assert q.next_to_send() == GOOD
    q.sent(seq=7, now=0.0)
    q.on_ack(7)
    out = []
    for phase in (Phase.COMPRESSING, Phase.COMPRESSING, Phase.EXTENDING, Phase.RESTING,
                  Phase.DONE):
        out += q.observe(1, phase)
    assert states(out) == [(1, PulseState.COMPRESSING), (1, PulseState.EXTENDING),
                           (1, PulseState.RESTING), (1, PulseState.DONE)]
    assert q.current is None and len(q) == 0


def test_invalid_pulses_are_rejected_with_the_limit_named():
    q = PulseQueue()
    cases = {
        'gamma_max is nan': Pulse(math.nan, 1.0, 1.0),
        'outside the joint limit': Pulse(math.radians(95.0), 1.0, 1.0),
        'exceeds the motor no-load speed': Pulse(1.0, 200.0, 1.0),
        'omega_e -1.0 rad/s must be > 0': Pulse(1.0, 1.0, -1.0),
    }
    for text, pulse in cases.items():
        event = q.submit(pulse)
        assert event.state is PulseState.REJECTED and text in event.reason
    assert len(q) == 0


def test_firmware_joint_limit_tightens_the_check():
    event = PulseQueue().submit(Pulse(1.2, 1.0, 1.0), joint_limit=1.0)
    assert event.state is PulseState.REJECTED and 'joint limit' in event.reason


def test_disabled_backend_rejects_with_the_contract_reason():
    event = PulseQueue().submit(GOOD, blocked=DISABLED_REASON)
    assert (event.state, event.reason) == (PulseState.REJECTED,
                                          'motors disabled: call /trident/enable')


def test_queue_holds_sixteen_pulses_then_rejects():
    q = PulseQueue()
    for i in range(16):
        assert q.submit(Pulse(1.0, 1.0, 1.0, id=i)).state is PulseState.QUEUED
    event = q.submit(Pulse(1.0, 1.0, 1.0, id=99))
    assert event.state is PulseState.REJECTED and 'queue full (16 pulses)' == event.reason


def test_nack_aborts_the_current_pulse_with_a_reason():
    q = PulseQueue()
    q.submit(GOOD)
    q.next_to_send()
    q.sent(3, 0.0)
    assert q.on_nack(4, ErrorCode.BUSY) == []  # another packet's NACK
    (event,) = q.on_nack(3, ErrorCode.NOT_ENABLED)
    assert event.state is PulseState.ABORTED and event.reason == DISABLED_REASON


def test_missing_ack_times_out():
    q = PulseQueue(ack_timeout=0.5)
    q.submit(GOOD)
    q.next_to_send()
    q.sent(3, 10.0)
    assert q.poll(10.4) == []
    (event,) = q.poll(10.6)
    assert event.state is PulseState.ABORTED and 'no acknowledgement' in event.reason


def test_an_active_phase_of_the_pulse_stands_in_for_an_ack_lost_on_the_link():
    q = PulseQueue(ack_timeout=0.5)
    q.submit(GOOD)
    q.next_to_send()
    q.sent(3, 10.0)
    assert states(q.observe(1, Phase.COMPRESSING)) == [(1, PulseState.COMPRESSING)]
    assert q.poll(11.0) == []  # no ACK ever came, and the pulse runs on
    q.on_ack(3)  # a late ACK changes nothing
    assert states(q.observe(1, Phase.DONE)) == [(1, PulseState.DONE)]


def test_firmware_abort_reason_is_reported():
    q = PulseQueue()
    q.submit(GOOD)
    q.next_to_send()
    q.sent(1, 0.0)
    q.on_ack(1)
    (event,) = q.observe(1, Phase.ABORTED, AbortReason.WATCHDOG)
    assert 'watchdog' in event.reason


def test_abort_all_aborts_current_then_queued_in_order():
    q = PulseQueue()
    for i in (1, 2, 3):
        q.submit(Pulse(1.0, 1.0, 1.0, id=i))
    q.next_to_send()
    events = q.abort_all('estop')
    assert states(events) == [(1, PulseState.ABORTED), (2, PulseState.ABORTED),
                              (3, PulseState.ABORTED)]
    assert {e.reason for e in events} == {'estop'}
    assert len(q) == 0


def test_stale_phase_of_a_previous_pulse_with_the_same_id_is_ignored_before_ack():
    q = PulseQueue()
    q.submit(Pulse(1.0, 1.0, 1.0, id=0))
    q.next_to_send()
    q.sent(5, 0.0)
    assert q.observe(0, Phase.DONE) == []
