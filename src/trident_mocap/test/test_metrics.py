"""Jump metrics on synthetic staircases with exactly known jumps (the sim cases: test_sim_*)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from trident_mocap.live import LiveAnalyzer
from trident_mocap.markers import MarkerError, build_track
from trident_mocap.metrics import Direction, MetricsError, MetricsParams, Telemetry, detect_jumps
from trident_mocap.summary import binned_displacement, summarize
from trident_mocap.synthetic import DT, FLIGHT, SLIP, staircase


def _track(t, xy, max_gap=10):
    return build_track(np.arange(len(t)), t, xy, np.zeros(len(t)), max_gap)


def test_staircase_jumps_are_found_and_measured() -> None:
    t, xy, truth = staircase(8)
    jumps = detect_jumps(_track(t, xy), MetricsParams())
    assert len(jumps) == 8
    for jump, (rise, lateral, net) in zip(jumps, truth, strict=True):
        assert jump.apex_rise == pytest.approx(rise, abs=5e-4)
        assert jump.lateral_displacement == pytest.approx(lateral, abs=5e-4)
        assert jump.net_rise == pytest.approx(net, abs=5e-4)
        assert jump.slip == pytest.approx(SLIP, abs=5e-4)
        assert jump.flight_duration == pytest.approx(FLIGHT * DT, abs=DT + 1e-9)
        assert jump.valid and jump.gap_frames == 0
        assert math.isnan(jump.motor_work) and math.isnan(jump.efficiency)
    assert [j.direction for j in jumps[:2]] == [Direction.LEFT, Direction.RIGHT]
    assert [j.index for j in jumps] == list(range(8))
    # Without telemetry a jump starts at the previous re-attachment.
    assert jumps[1].start_time == pytest.approx(jumps[0].apex_time)


def test_jump_with_too_many_gap_frames_is_flagged_and_left_out_of_the_summary() -> None:
    t, xy, _ = staircase(6)
    clean = detect_jumps(_track(t, xy), MetricsParams())
    xy = xy.copy()
    lo = int(round(clean[2].liftoff_time / DT))
    xy[lo - 6:lo + 2] = np.nan  # 8-frame occlusion: interpolated, but counts as gap frames
    xy[lo + 4:lo + 8] = np.nan
    params = MetricsParams(max_gap_frames=10)
    jumps = detect_jumps(_track(t, xy), params)
    assert len(jumps) == 6
    assert jumps[2].gap_frames >= 12 and not jumps[2].valid
    assert all(j.valid for k, j in enumerate(jumps) if k != 2)
    summary = summarize(jumps)
    assert summary['all']['jumps'] == 5 and summary['all']['flagged'] == 1
    others = [j.apex_rise for j in jumps if j.valid]
    assert summary['all']['apex_rise'].mean == pytest.approx(np.mean(others))
    assert summary['all']['apex_rise'].n == 5


def test_long_occlusion_at_the_apex_stays_nan_and_flags_the_jump() -> None:
    t, xy, _ = staircase(3)
    clean = detect_jumps(_track(t, xy), MetricsParams())
    xy = xy.copy()
    apex = int(round(clean[1].apex_time / DT))
    xy[apex - 8:apex + 8] = np.nan  # longer than max_gap: never invented
    jumps = detect_jumps(_track(t, xy, max_gap=10), MetricsParams())
    flagged = [j for j in jumps if not j.valid]
    assert flagged and flagged[0].gap_frames >= 16


def test_summary_by_direction_and_binned_displacement() -> None:
    t, xy, truth = staircase(10)
    track = _track(t, xy)
    jumps = detect_jumps(track, MetricsParams())
    summary = summarize(jumps)
    assert summary['left']['jumps'] == 5 and summary['right']['jumps'] == 5
    assert summary['vertical']['jumps'] == 0
    assert summary['left']['lateral_displacement'].mean < 0 < summary[
        'right']['lateral_displacement'].mean
    binned = binned_displacement(track, jumps, align='liftoff')
    assert set(binned) == {'all', 'left', 'right'}
    right = binned['right']
    k = int(np.argmax(right.dy_mean))
    assert right.dy_mean[k] == pytest.approx(truth[1][0], abs=1e-3)
    assert right.dy_std[k] < 1e-3
    assert right.dy_mean[-1] == pytest.approx(truth[1][2], abs=1e-3)
    assert binned['all'].n == 10


def test_motor_work_and_efficiency_from_currents() -> None:
    t, xy, truth = staircase(3)
    tel_t = np.arange(0.0, t[-1], 0.005)
    gamma = np.zeros((len(tel_t), 2))
    gamma_dot = np.full((len(tel_t), 2), 2.0)  # [rad/s]
    current = np.full((len(tel_t), 2), 0.5)  # [A]
    params = MetricsParams(k_t=0.1, gear_ratio=2.0)
    tel = Telemetry.from_streams(tel_t, gamma, gamma_dot, current_t=tel_t, current=current)
    jumps = detect_jumps(_track(t, xy), params, tel)
    power = 2 * 0.1 * 2.0 * 0.5 * 2.0  # two joints of k_t * N * i * gdot [W]
    for jump in jumps:
        assert jump.motor_work == pytest.approx(power * jump.duration, rel=1e-9)
        expected = params.total_mass * params.g * jump.apex_rise / jump.motor_work
        assert jump.efficiency == pytest.approx(expected)
        assert jump.specific_resistance == pytest.approx(1.0 / expected)


def test_currents_that_start_late_are_unknown_before_not_held_constant() -> None:
    """A motor-current stream that began mid-way (a late subscription) invents nothing.

    Joint states cover the whole capture; currents only from just after the first jump's
    lift-off, and at first during the pulse (1.6 A). Held back to the start, that current
    would make the first stance all 'torque on' and its onset the stance start. Instead: the
    first jump's work is unknown (NaN) and its onset comes from the samples with currents;
    the later jumps, fully covered, get the exact work.
    """
    t, xy, _ = staircase(3)
    clean = detect_jumps(_track(t, xy), MetricsParams())
    tel_t = np.arange(0.0, t[-1], 0.005)
    onsets = [j.liftoff_time - 0.04 for j in clean]
    on = np.zeros(len(tel_t), bool)
    for j, t0 in zip(clean, onsets, strict=True):
        on |= (tel_t >= t0) & (tel_t <= j.apex_time)
    current = np.where(on[:, None], 1.6, 0.0) * [1.0, -1.0]
    gamma_dot = np.where(on[:, None], 2.0, 0.0) * [1.0, -1.0]
    late = tel_t >= clean[0].liftoff_time - 0.01
    params = MetricsParams(k_t=0.1)
    tel = Telemetry.from_streams(tel_t, np.zeros((len(tel_t), 2)), gamma_dot,
                                 current_t=tel_t[late], current=current[late])
    assert np.isnan(tel.current[~late]).all()
    jumps = detect_jumps(_track(t, xy), params, tel)
    assert math.isnan(jumps[0].motor_work)
    assert jumps[0].start_time > clean[0].liftoff_time - 0.02  # not the stance start
    for jump, t0 in zip(jumps[1:], onsets[1:], strict=True):
        assert t0 - 0.0051 <= jump.start_time < t0
        # 2 joints * k_t 0.1 * 1.6 A * 2 rad/s = 0.64 W from the onset to the apex
        assert jump.motor_work == pytest.approx(0.64 * (jump.apex_time - t0), abs=0.64 * 0.006)


def test_pulse_onset_from_joint_angles_starts_the_jump() -> None:
    t, xy, _ = staircase(2)
    first = detect_jumps(_track(t, xy), MetricsParams())[0]
    tel_t = np.arange(0.0, t[-1], 0.005)
    onset = first.liftoff_time - 0.05
    g1 = np.clip((tel_t - onset) * 20.0, 0.0, None)  # compresses from 0 at the onset
    gamma = np.stack([g1, -g1], axis=1)
    tel = Telemetry.from_streams(tel_t, gamma, np.zeros_like(gamma))
    jump = detect_jumps(_track(t, xy), MetricsParams(), tel)[0]
    assert jump.start_time == pytest.approx(onset, abs=0.006)
    assert jump.stance_duration == pytest.approx(0.05, abs=0.006)
    assert math.isnan(jump.motor_work)  # angles only: no work


def test_pulse_onset_from_the_torque_step() -> None:
    t, xy, _ = staircase(2)
    first = detect_jumps(_track(t, xy), MetricsParams())[0]
    tel_t = np.arange(0.0, t[-1], 0.005)
    onset = first.liftoff_time - 0.04
    torque = np.where(tel_t[:, None] >= onset, [0.2, -0.2], [0.01, 0.0])  # PD holding, then on
    tel = Telemetry.from_streams(tel_t, np.zeros((len(tel_t), 2)), np.ones((len(tel_t), 2)),
                                 torque=torque)
    jump = detect_jumps(_track(t, xy), MetricsParams(), tel)[0]
    assert onset - 0.0051 <= jump.start_time < onset
    assert jump.motor_work == pytest.approx(0.0, abs=0.01 * 0.006)


def test_markers_that_join_mid_stance_give_the_first_jump_its_pulse_onset() -> None:
    """A capture whose marker stream begins during the first stance: same start and work.

    The head is pinned all stance long, so the first hold of such a capture opens at its
    first frame, after the pulse onset (a recorder or a mocap node that joined late). The
    telemetry, which began earlier, still has the onset: the torque step 40 ms before lift-off.
    Expected, by hand: start within one telemetry step (5 ms) before the onset, as for the
    whole capture; work = 2 joints * 0.2 N*m * 1 rad/s = 0.4 W from the start to the apex,
    less half a step (the trapezoid over the 5 ms step in which the torque switches on), the
    same in both.
    """
    t, xy, _ = staircase(2)
    first = detect_jumps(_track(t, xy), MetricsParams())[0]
    tel_t = np.arange(0.0, t[-1], 0.005)
    onset = first.liftoff_time - 0.04
    torque = np.where(tel_t[:, None] >= onset, [0.2, -0.2], [0.0, 0.0])
    gamma_dot = np.where(tel_t[:, None] >= onset, [1.0, -1.0], [0.0, 0.0])
    tel = Telemetry.from_streams(tel_t, np.zeros((len(tel_t), 2)), gamma_dot, torque=torque)
    whole = detect_jumps(_track(t, xy), MetricsParams(), tel)[0]
    late = t >= onset + 0.02  # markers from mid-stance on
    joined = detect_jumps(build_track(np.flatnonzero(late), t[late], xy[late],
                                      np.zeros(int(late.sum())), 10), MetricsParams(), tel)[0]
    for jump in (whole, joined):
        assert onset - 0.0051 <= jump.start_time < onset
        assert jump.motor_work == pytest.approx(
            0.4 * (jump.apex_time - jump.start_time - 0.0025), rel=1e-9)
    assert joined.start_time == whole.start_time and joined.duration == whole.duration
    assert joined.motor_work == whole.motor_work


def test_work_needs_currents_or_torques() -> None:
    t = np.arange(10) * 0.01
    tel = Telemetry.from_streams(t, np.zeros((10, 2)), np.zeros((10, 2)))
    with pytest.raises(MetricsError, match='no motor currents or joint torques'):
        tel.joint_power(MetricsParams())
    with pytest.raises(MetricsError, match='power_source=current but no motor currents'):
        tel.joint_power(MetricsParams(power_source='current'))


@pytest.mark.parametrize(('field', 'value', 'pattern'), [
    ('total_mass', 0.0, 'total_mass = 0.0: must be a finite number > 0'),
    ('hold_tolerance', math.nan, 'hold_tolerance = nan'),
    ('k_t', -1.0, 'k_t -1.0 must be >= 0'),
    ('power_source', 'magic', "power_source 'magic'"),
])
def test_bad_parameters_are_rejected(field: str, value: object, pattern: str) -> None:
    with pytest.raises(MetricsError, match=pattern):
        MetricsParams(**{field: value})


def test_live_chunks_report_the_same_jumps_as_one_batch_run() -> None:
    rng = np.random.default_rng(7)
    t, xy, _ = staircase(12, seed=7)
    xy[rng.random(len(t)) < 0.03] = np.nan
    keep = rng.random(len(t)) > 0.03  # dropped frames
    frames = np.arange(len(t))[keep]
    t, xy = t[keep], xy[keep]
    batch = detect_jumps(build_track(frames, t, xy, np.zeros(len(t)), 10), MetricsParams())
    live = LiveAnalyzer(MetricsParams(), max_gap=10)
    reported = []
    i = 0
    while i < len(t):
        k = int(rng.integers(1, 25))
        live.add_head(frames[i:i + k], t[i:i + k], xy[i:i + k], np.zeros(len(t[i:i + k])))
        reported += live.update()
        i += k
    assert len(batch) == 12
    assert reported == batch
    assert len(live.head.columns()[0]) < len(t) / 3  # the buffer was trimmed


def test_live_buffer_does_not_hoard_telemetry_without_mocap() -> None:
    live = LiveAnalyzer(MetricsParams(), max_gap=10, keep_time=1.0)
    for k in range(1000):  # 5 s of 200 Hz joint states, no markers
        live.add_joints(k * 0.005, np.zeros(2), np.zeros(2), np.zeros(2))
        if k % 20 == 0:
            assert live.update() == []
    assert len(live.joints.columns()[0]) <= 1.0 / 0.005 + 21


def test_live_restarts_when_the_frame_count_restarts() -> None:
    t, xy, _ = staircase(3, seed=2)
    live = LiveAnalyzer(MetricsParams(), max_gap=10)
    live.add_head(np.arange(len(t)) + 50_000, t, xy, np.zeros(len(t)))
    first = live.update()
    live.add_head(np.arange(len(t)), t + 100.0, xy, np.zeros(len(t)))  # Vicon restarted
    second = live.update()
    assert live.restarts == 1
    assert len(first) == len(second) == 3
    assert [j.index for j in second] == [3, 4, 5]
    assert [j.apex_rise for j in second] == pytest.approx([j.apex_rise for j in first])


def test_track_refuses_a_corrupt_frame_count() -> None:
    with pytest.raises(MarkerError, match='frame numbers jump from 2 to 4000000000'):
        build_track(np.array([1, 2, 4_000_000_000]), np.zeros(3), np.zeros((3, 2)), np.zeros(3),
                    10)
