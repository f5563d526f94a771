"""calibrate simulates what the model does: the rest, the stillness check, the outlier warning.

docs/calibration.md#the-fit (the head is not pinned once the command is over: with
c_y >= m*g' it lifts off again and floats through the rest) and #inputs (the robot must be
still before each pulse). Recordings are made by the model (trident_sim.studies.synthetic).
"""
from __future__ import annotations

from dataclasses import replace
import math
import re

from calibration_data import BASE, DEG, TRUTH
import numpy as np
import pytest

from trident_common.frames import wall_rotation
from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand
from trident_sim.integrator import BatchIntegrator, PulseArrays, rest_state
from trident_sim.params import ParamError
from trident_sim.studies import calibrate as cli
from trident_sim.studies.identify import OUTLIER, Noise, calibrate, simulate_jumps
from trident_sim.studies.recordings import NOT_STILL, Stillness
from trident_sim.studies.synthetic import record_jumps, recording_from_raw

# The issue's example: a lateral pulse with c_y 0.60 N > m*g' (0.50 N). The command ends at
# 80.6 ms, the head lifts off again at 89 ms and floats through the rest, drifting sideways.
FLOATER = replace(BASE, c_y=0.60)
REST = 0.2  # [s] long enough for the float to drift millimetres, short enough to be cheap
FLOAT_PULSES = [Pulse(50 * DEG, 2000 * DEG, 900 * DEG, REST, id=0),
                Pulse(70 * DEG, -1500 * DEG, 700 * DEG, REST, id=1),
                Pulse(50 * DEG, -2000 * DEG, 900 * DEG, REST, id=2),
                Pulse(70 * DEG, 1500 * DEG, 700 * DEG, REST, id=3)]


def test_the_floating_head_after_the_command_is_simulated_and_its_drag_recovered():
    # The model itself: a lift-off after the command is over, and the head moving sideways.
    p = FLOAT_PULSES[0]
    out = BatchIntegrator(FLOATER).run(
        PulseArrays(*(np.array([v]) for v in (p.gamma_max, p.omega_c, p.omega_e, REST))),
        rest_state(1), mode='climb', record=True)
    t_end = PulseCommand(p).t_extend_end
    late = [t for t, what in out.events[0] if what == 'liftoff' and t > t_end]
    assert late and late[0] < t_end + 0.02, out.events[0]
    tr = out.traces[0]
    x_end = np.interp(t_end, np.array(tr.t), np.array(tr.y)[:, 0])
    assert abs(out.y[0, 0] - x_end) > 0.003  # millimetres of drift after the command

    raw = record_jumps(FLOATER, FLOAT_PULSES, np.random.default_rng(11))
    rec = recording_from_raw(raw, FLOATER)
    assert len(rec.jumps) == 4 and rec.skipped == []
    # The former cut (the simulation stopped at the end of extension, the head taken as
    # pinned from there) misses the floating jump's lateral displacement by millimetres.
    cut = [replace(j, pulse=replace(j.pulse, rest_time=0.0), t_end=np.zeros(0))
           for j in rec.jumps]
    pinned = simulate_jumps(FLOATER, cut)
    assert abs(pinned.net_dx[0] - rec.jumps[0].net_dx) > 0.003
    truth = simulate_jumps(FLOATER, rec.jumps)
    assert abs(truth.net_dx[0] - rec.jumps[0].net_dx) < 0.001
    # From the published drag, c_y is recovered with the float simulated, no warnings.
    cal = calibrate(BASE, rec.jumps, ('c_y',))
    lo, hi = cal.ci95[0]
    assert lo <= FLOATER.c_y <= hi, (cal.estimate, lo, hi)
    assert hi - lo < 0.02
    assert cal.warnings == []
    assert max(abs(r.net_dx) for r in cal.after) < 0.0015  # 3 sigma of the head noise


def test_a_jump_far_outside_the_noise_is_warned_about(lab_recording):
    jumps = list(lab_recording.jumps[:3])
    jumps[2] = replace(jumps[2], net_dx=jumps[2].net_dx + 0.012)  # a 12 mm lateral error
    start = replace(TRUTH, slip=BASE.slip)
    cal = calibrate(start, jumps, ('slip',))
    bad = [w for w in cal.warnings if 'far outside the noise' in w]
    assert len(bad) == 1 and jumps[2].source in bad[0] and 'lateral displacement' in bad[0]
    sigma = abs(cal.after[2].net_dx) / Noise().head
    assert sigma > OUTLIER and f'({sigma:.0f} sigma)' in bad[0]


def moving_before(raw, k, head_drop=0.003, joint_swing=2 * DEG):
    """Return ``raw`` with the robot still settling in the 0.1 s before pulse ``k``.

    As after a late landing: the head drops ``head_drop`` and joint 1 swings
    ``joint_swing`` over the window, arriving at the recorded pose at the pulse start.
    """
    t0 = raw.starts[k]
    w = 0.1
    markers, gamma = raw.markers.copy(), raw.gamma.copy()
    fm = (raw.t_marker > t0 - w - 0.02) & (raw.t_marker <= t0)
    up = wall_rotation(TRUTH.alpha)[:, 1]  # the wall's y axis in the world
    markers[fm] += head_drop * ((t0 - raw.t_marker[fm]) / w)[:, None, None] * up
    fj = (raw.t_joint > t0 - w - 0.02) & (raw.t_joint <= t0)
    gamma[fj, 0] += joint_swing * (t0 - raw.t_joint[fj]) / w
    return replace(raw, markers=markers, gamma=gamma)


def test_a_jump_that_starts_while_the_robot_still_moves_is_skipped_or_flagged(lab_raw,
                                                                             lab_recording,
                                                                             lab_fit):
    # The still recording passes the check.
    assert lab_recording.not_still == 0 and lab_recording.flagged == []
    moving = moving_before(lab_raw, 1)
    rec = recording_from_raw(moving, TRUTH)
    assert len(rec.jumps) == 3 and rec.not_still == 1
    assert 'pulse 1' in rec.skipped[0] and NOT_STILL in rec.skipped[0]
    # the travel reported: 3 mm and 2 deg, up to the markers' noise on the slope
    head_mm = float(re.search(r'head ([0-9.]+) mm', rec.skipped[0]).group(1))
    joint_deg = float(re.search(r'joints ([0-9.]+) deg', rec.skipped[0]).group(1))
    assert 2.7 < head_mm < 3.3 and 1.9 < joint_deg < 2.1, rec.skipped[0]
    flagged = recording_from_raw(moving, TRUTH, still=Stillness(action='flag'))
    assert len(flagged.jumps) == 4 and flagged.skipped == [] and flagged.not_still == 1
    assert NOT_STILL in flagged.jumps[1].flags[0] and flagged.flagged == list(
        flagged.jumps[1].flags)
    # Joints alone: a swing with the head held still is caught too.
    joints_only = recording_from_raw(moving_before(lab_raw, 2, head_drop=0.0), TRUTH)
    assert joints_only.not_still == 1 and 'pulse 2' in joints_only.skipped[0]
    # The report counts it (the fit here is the still recording's: only the counts matter).
    report = cli.format_report(lab_fit, flagged)
    assert '1 jumps not still before their pulse (stillness check: 1 flagged and kept' in report
    assert f'flagged: {flagged.flagged[0]}' in report
    with pytest.raises(ParamError, match='stillness action'):
        Stillness(action='ignore')
    with pytest.raises(ParamError, match='head threshold'):
        Stillness(head=math.nan)
