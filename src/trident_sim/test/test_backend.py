from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest

from trident_common.frames import wall_to_world
from trident_common.pulse import DISABLED_REASON, QUEUE_DEPTH, Pulse, PulseState
from trident_sim.backend import SimBackend, start_state
from trident_sim.markers import MarkerConfig, MarkerSource, marker_positions_wall
from trident_sim.params import RobotParams
from trident_sim.plant import PlantState

P = RobotParams()
VERTICAL = Pulse(math.radians(90), math.radians(1000), math.radians(900), 0.05, id=7)


def run_until(backend, predicate, limit=5000):
    events = []
    for _ in range(limit):
        events += backend.tick()
        if predicate(events):
            return events
    raise AssertionError(f'not reached in {limit} ticks: {events}')


def test_pulse_while_disabled_is_rejected_with_the_reason():
    b = SimBackend(P)
    ev = b.submit(VERTICAL)
    assert ev.state is PulseState.REJECTED and ev.reason == DISABLED_REASON


def test_pulse_runs_through_every_state_in_order_and_the_robot_climbs():
    b = SimBackend(P)
    b.enable()
    assert b.submit(VERTICAL).state is PulseState.QUEUED
    events = run_until(b, lambda e: any(x.state is PulseState.DONE for x in e))
    assert [e.state for e in events] == [PulseState.COMPRESSING, PulseState.EXTENDING,
                                         PulseState.RESTING, PulseState.DONE]
    assert events[-1].t == pytest.approx(0.09 + 0.1 + 0.05, abs=2e-3)
    assert [k for _, k in b.plant.events] == ['liftoff', 'apex', 'attach']
    assert b.plant.state.head[1] > 0.05


def test_zero_rest_skips_resting_and_queue_runs_back_to_back():
    b = SimBackend(P)
    b.enable()
    for i in range(3):
        b.submit(replace(VERTICAL, rest_time=0.0, id=i))
    events = run_until(b, lambda e: sum(x.state is PulseState.DONE for x in e) == 3)
    assert [(e.pulse_id, e.state) for e in events if e.state is not PulseState.EXTENDING] == [
        (i, s) for i in range(3) for s in (PulseState.COMPRESSING, PulseState.DONE)]


def test_queue_full_and_invalid_pulses_are_rejected_naming_the_problem():
    b = SimBackend(P)
    b.enable()
    for i in range(QUEUE_DEPTH):
        assert b.submit(replace(VERTICAL, id=i)).state is PulseState.QUEUED
    full = b.submit(replace(VERTICAL, id=99))
    assert full.state is PulseState.REJECTED and 'queue full' in full.reason
    b = SimBackend(P)
    b.enable()
    too_far = b.submit(replace(VERTICAL, gamma_max=math.radians(100)))
    assert too_far.state is PulseState.REJECTED and 'joint limit' in too_far.reason
    nan = b.submit(replace(VERTICAL, omega_e=math.nan))
    assert nan.state is PulseState.REJECTED and 'omega_e' in nan.reason


def test_estop_aborts_running_and_queued_pulses_and_latches():
    b = SimBackend(P)
    b.enable()
    b.submit(replace(VERTICAL, id=1))
    b.submit(replace(VERTICAL, id=2))
    run_until(b, lambda e: bool(e))
    aborted = b.estop()
    assert [(e.pulse_id, e.state, e.reason) for e in aborted] == [
        (1, PulseState.ABORTED, 'estop'), (2, PulseState.ABORTED, 'estop')]
    assert 'estop latched' in b.submit(VERTICAL).reason
    assert b.telemetry().estop and not b.telemetry().enabled
    b.enable()
    assert b.submit(VERTICAL).state is PulseState.QUEUED


def test_simulation_error_aborts_disables_and_resets_without_raising():
    b = SimBackend(P)
    b.enable()
    b.submit(VERTICAL)
    run_until(b, lambda e: bool(e))
    bad = b.plant.state
    b.plant.set_state(PlantState(theta=bad.theta, theta_dot=np.array([np.nan, 0, 0]),
                                 head=bad.head))
    events = b.tick()
    assert [e.state for e in events] == [PulseState.ABORTED]
    assert events[0].reason.startswith('simulation error')
    assert b.errors == 1 and 'not finite' in b.last_error and not b.enabled
    b.tick()  # keeps running from a sane state
    assert np.all(np.isfinite(b.plant.state.theta_dot))


def test_telemetry_reports_torque_current_and_duty():
    b = SimBackend(P)
    b.enable()
    b.submit(VERTICAL)
    for _ in range(5):
        b.tick()
    tel = b.telemetry()
    assert tel.tau[0] > 0 > tel.tau[1]  # joint 2 mirrored
    assert tel.current[0] == pytest.approx(tel.tau[0] / P.k_t)
    assert -1.0 <= tel.duty[1] < 0 < tel.duty[0] <= 1.0
    assert tel.gamma[0] > 0 > tel.gamma[1]


def test_start_state_sets_head_and_joint_angles():
    s = start_state((0.1, 0.2), -1.0, (0.3, -0.2))
    assert s.theta == pytest.approx([-1.0, -0.7, -0.9])
    assert s.gamma == pytest.approx([0.3, -0.2])
    assert s.head == pytest.approx([0.1, 0.2])


def test_marker_layout_follows_the_contract():
    head, th1 = np.array([0.1, 0.3]), 0.4
    m = marker_positions_wall(head, th1)
    e1 = np.array([math.cos(th1), math.sin(th1)])
    n1 = np.array([-e1[1], e1[0]])
    assert m[:, :2] == pytest.approx(np.array([head + 0.02 * e1, head - 0.02 * e1,
                                               head + 0.02 * n1, head - 0.02 * n1]))
    assert m.mean(axis=0) == pytest.approx([0.1, 0.3, 0.015])
    d = m[0] - m[1]
    assert math.atan2(d[1], d[0]) == pytest.approx(th1)


def test_marker_source_applies_frame_origin_latency_drops_and_occlusion():
    origin = (1.0, 2.0, 0.5)
    src = MarkerSource(MarkerConfig(latency=0.03, origin=origin, alpha=0.3))
    src.capture(0.0, (0.1, 0.3), 0.4)
    assert src.due(0.02) == []
    (frame,) = src.due(0.03)
    ref = wall_to_world(marker_positions_wall(np.array([0.1, 0.3]), 0.4), alpha=0.3,
                        origin=np.array(origin))
    assert frame.positions == pytest.approx(ref) and frame.frame_number == 0
    lossy = MarkerSource(MarkerConfig(drop_rate=0.3, occlusion_rate=0.2, noise=1e-3, seed=3))
    for k in range(1000):
        lossy.capture(k * 0.01, np.zeros(2), 0.0)
    frames = lossy.due(100.0)
    assert 200 < lossy.dropped < 400 and len(frames) == 1000 - lossy.dropped
    occ = np.array([f.occluded for f in frames])
    assert 0.15 < occ.mean() < 0.25
    assert np.all(np.array([f.positions for f in frames])[occ] == 0.0)
    numbers = [f.frame_number for f in frames]
    assert numbers == sorted(numbers) and numbers[-1] <= 999
    with pytest.raises(ValueError, match='drop_rate'):
        MarkerConfig(drop_rate=1.5)


def test_periodic_dropouts_lose_the_whole_cluster_for_their_duration():
    """0.5 s lost every 3 s at 100 Hz: frames at t in [0, 0.5) and [3, 3.5) are missing."""
    src = MarkerSource(MarkerConfig(dropout_period=3.0, dropout_duration=0.5))
    for k in range(600):
        src.capture(k * 0.01, (0.0, 0.0), -math.pi / 2)
    kept = [f.t for f in src.due(10.0)]
    assert src.dropped == 100 and len(kept) == 500
    assert min(kept) == pytest.approx(0.5) and not any(3.0 <= t < 3.5 - 1e-9 for t in kept)
    with pytest.raises(ValueError, match='dropout_duration'):
        MarkerConfig(dropout_duration=-1.0)
