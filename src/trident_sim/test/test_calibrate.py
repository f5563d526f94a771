"""Calibration from recorded jumps: recordings made by the model with known altered parameters.

The recordings and the fits that several tests check are made once per session (conftest.py).
The full coverage study of the intervals is ``python bench/bench_calibrate.py --coverage 20``;
here a few trials check it (docs/calibration.md#checks).
"""
from __future__ import annotations

from dataclasses import replace
import math
import pathlib

from calibration_data import BASE, MOTOR_TRUTH, TRUE, TRUTH, lab_pulses, write_bag
import numpy as np
import pytest
import yaml

from trident_common import names
from trident_common.pulse import Pulse
from trident_sim.params import ParamError, load_params
from trident_sim.studies import calibrate as cli
from trident_sim.studies.identify import FitError, calibrate, without_currents
from trident_sim.studies.recordings import (
    NexusChannels,
    RecordingError,
    read_bag,
    read_nexus_capture,
    read_pulse_log,
    write_pulse_log,
)
from trident_sim.studies.synthetic import (
    ANGLE_CHANNELS,
    CURRENT_CHANNELS,
    CURRENT_SENSOR,
    record_jumps,
    recording_from_raw,
    write_nexus_capture,
)


def recording(n, seed, params=TRUTH, pulses=None):
    raw = record_jumps(params, pulses or lab_pulses(n), np.random.default_rng(seed))
    return raw, recording_from_raw(raw, params)


def covers(cal, name, truth):
    lo, hi = cal.ci95[cal.names.index(name)]
    return lo <= truth <= hi


def test_altered_parameters_are_recovered_within_their_intervals(lab_recording, lab_fit):
    rec, cal = lab_recording, lab_fit
    assert len(rec.jumps) == 4 and rec.skipped == []
    assert all(j.t_current.size > 0 for j in rec.jumps)  # the motor currents are fitted too
    assert cal.cost_after < 0.2 * cal.cost_before
    assert cal.warnings == [] and cal.not_identifiable == []
    for k, name in enumerate(cal.names):
        lo, hi = cal.ci95[k]
        assert lo <= TRUE[name] <= hi, (name, cal.estimate[k], lo, hi)
        # informative, not just wide (the slip's: 12% since the net rise is taken over the
        # rest, where the model's head floats at C_y 0.675 N; 10% when the rest was cut off)
        assert hi - lo < 0.15 * TRUE[name], (name, lo, hi)
    # The fitted robot reproduces the jumps to the noise level.
    assert max(r.joint_rms for r in cal.after) < 0.004
    assert max(r.current_rms for r in cal.after) < 0.025  # 15 mA sensor noise
    assert max(abs(r.net_dy) for r in cal.after) < 0.0015


def test_motor_currents_narrow_the_stall_torque_and_no_load_speed_intervals():
    # A motor that is weaker and faster: from the joint traces alone only a combination of
    # the two scales shows; the currents (torque / k_t on the envelope) separate them.
    # Rest 0.3 s: the recording of the intervals' comparison as it was made before the rest
    # was simulated (same samples, same noise draws; with 3 jumps and 2 degrees of freedom the
    # comparison of two cluster-robust widths depends on the draw).
    _, rec = recording(0, seed=21, params=MOTOR_TRUTH, pulses=lab_pulses(3, 0.3))
    fit = ('stall_scale', 'speed_scale')
    kinematic = calibrate(BASE, without_currents(rec.jumps), fit)
    full = calibrate(BASE, rec.jumps, fit)
    assert full.not_identifiable == [] and full.warnings == []
    width = {name: (np.diff(full.ci95[k])[0], np.diff(kinematic.ci95[k])[0])
             for k, name in enumerate(fit)}
    for name in fit:
        assert covers(full, name, TRUE[name]), (name, full.estimate, full.ci95)
        assert width[name][0] < width[name][1], (name, width)
    assert width['stall_scale'][0] < 0.5 * width['stall_scale'][1], width
    assert width['stall_scale'][0] < 0.02, width


def test_intervals_cover_the_truth_at_about_their_nominal_rate():
    # Slip fitted alone (the rest of the robot known) in 4 independent trials of 3 fast
    # jumps (lateral and mid regime): with right intervals 2 or more misses have probability
    # 0.014; intervals half as wide as they should be miss ~30% each (P(>= 3 hits) = 0.65).
    # The full study, 20 trials of C_y and slip, is bench/bench_calibrate.py --coverage
    # (docs/calibration.md#checks).
    fast = [p for p in lab_pulses(24) if p.omega_e > 600 * math.pi / 180 and p.gamma_max < 1.5]
    start = replace(TRUTH, slip=BASE.slip)
    _, rec = recording(0, seed=100, pulses=fast[:12])
    assert len(rec.jumps) == 12
    hits = [covers(calibrate(start, rec.jumps[k:k + 3], ('slip',)), 'slip', TRUTH.slip)
            for k in range(0, 12, 3)]
    assert sum(hits) >= 3, hits


def test_a_parameter_the_jumps_cannot_identify_is_flagged_not_given_a_tight_interval():
    # Lateral pulses never reach the joint stops: its stiffness has no effect on them.
    lateral = [Pulse(50 * math.pi / 180, s * 2000 * math.pi / 180, 900 * math.pi / 180, 0.3,
                     id=k) for k, s in enumerate((1, -1, 1))]
    _, rec = recording(0, seed=5, pulses=lateral)
    cal = calibrate(BASE, rec.jumps, ('slip', 'stop_stiffness'))
    assert cal.not_identifiable == ['stop_stiffness']
    assert any('stop_stiffness is not identifiable' in w for w in cal.warnings)
    k = cal.names.index('stop_stiffness')
    assert math.isinf(cal.std[k])
    text = cli.overlay_yaml(cal, ['lab.bag'], '75:1')
    assert 'stop_stiffness: not identifiable' in text and '\n  stop_stiffness:' not in text


def test_unknown_parameter_and_too_few_jumps_are_refused(lab_recording):
    jumps = lab_recording.jumps
    with pytest.raises(ParamError, match='cannot fit c_z'):
        calibrate(BASE, jumps, ('c_z',))
    with pytest.raises(ParamError, match='at least 3'):
        calibrate(BASE, jumps[:2], ('slip',))


def test_a_fit_that_does_not_converge_raises(lab_recording):
    with pytest.raises(FitError, match='did not converge'):
        calibrate(BASE, lab_recording.jumps[:3], ('c_y', 'stall_scale'), max_evaluations=2)


# -- bags -----------------------------------------------------------------------------------
def known_robot(path: pathlib.Path) -> str:
    """Write a robot-file overlay with the lab robot's C_y and stall torque (slip unknown)."""
    path.write_text(yaml.safe_dump({
        'drag': {'vertical': {'value': TRUTH.c_y, 'unit': 'N', 'source': 'test'}},
        'motor': {'presets': {'75:1': {'stall_torque': {
            'value': TRUTH.tau_stall, 'unit': 'N*m', 'source': 'test'}}}}}))
    return str(path)


def test_bag_read_back_gives_the_same_jumps(lab_recording, lab_bag):
    back = read_bag(lab_bag, TRUTH)
    assert len(back.jumps) == len(lab_recording.jumps) and back.skipped == []
    for a, b in zip(back.jumps, lab_recording.jumps, strict=True):
        assert a.pulse.gamma_max == b.pulse.gamma_max and a.t.size == b.t.size
        assert a.gamma == pytest.approx(b.gamma, abs=1e-9)
        assert a.current == pytest.approx(b.current, abs=1e-9) and a.current.size > 0
        assert (a.apex_dy, a.net_dx, a.net_dy) == pytest.approx((b.apex_dy, b.net_dx,
                                                                 b.net_dy), abs=2e-5)
    assert all(j.t_current.size == 0 for j in read_bag(lab_bag, TRUTH, currents=False).jumps)


def test_calibrate_cli_writes_report_plots_and_an_overlay_the_studies_load(lab_bag, tmp_path,
                                                                           capsys):
    out = tmp_path / 'cal'
    start = known_robot(tmp_path / 'known.yaml')
    assert cli.main([str(lab_bag), '--fit', 'slip', '--params', start, '--out', str(out)]) == 0
    for name in ('report.txt', 'residuals.csv', 'overlay.png', cli.OVERLAY_NAME):
        assert (out / name).stat().st_size > 0, name
    report = (out / 'report.txt').read_text()
    assert '95% CI' in report and 'correlation' in report and '4 jumps used' in report
    assert 'motor currents of 4 jumps used' in report and 'estimated from the scatter' in report
    overlay = (out / cli.OVERLAY_NAME).read_text()
    assert f'calibrated from {lab_bag} on' in overlay
    calibrated = load_params(str(out / cli.OVERLAY_NAME))
    assert calibrated.slip == pytest.approx(TRUTH.slip, abs=3e-4)
    assert calibrated.kp == BASE.kp and calibrated.c_y == BASE.c_y  # only the slip is in it
    assert 'params_file:=' in capsys.readouterr().out


def test_bad_bags_give_a_clear_error_and_write_nothing(lab_raw, lab_bag, tmp_path, capsys):
    no_markers = tmp_path / 'no_markers'
    write_bag(no_markers, lab_raw, drop_topic=names.MOCAP_MARKERS)
    out = tmp_path / 'out'
    assert cli.main([str(no_markers), '--out', str(out)]) == 1
    assert f'lacks {names.absolute(names.MOCAP_MARKERS)}' in capsys.readouterr().err
    assert cli.main([str(tmp_path / 'missing'), '--out', str(out)]) == 1
    assert 'no such bag' in capsys.readouterr().err
    assert cli.main([str(lab_bag), '--fit', 'c_z', '--out', str(out)]) == 1
    assert 'cannot fit c_z' in capsys.readouterr().err
    assert cli.main([str(lab_bag), '--fit', 'c_y,stall_scale', '--max-evaluations', '2',
                     '--out', str(out)]) == 3
    assert 'nothing written' in capsys.readouterr().err
    assert not out.exists()


def test_jumps_with_gaps_are_skipped_and_counted(lab_raw, tmp_path):
    t0 = lab_raw.starts[1]
    holed = tmp_path / 'holed'
    write_bag(holed, lab_raw, gap=(t0 + 0.05, t0 + 0.09))  # 40 ms without joint samples
    rec = read_bag(holed, TRUTH)
    assert len(rec.jumps) == 3 and len(rec.skipped) == 1
    assert 'pulse 1: joint samples have a' in rec.skipped[0] and 'gap' in rec.skipped[0]
    with pytest.raises(RecordingError, match='need at least 8'):
        rec.require(8)


# -- Nexus captures with a pulse log --------------------------------------------------------
CHANNEL_ARGS = ['--angle-channels', *ANGLE_CHANNELS, '--current-channels', *CURRENT_CHANNELS,
                '--current-scale', str(1.0 / CURRENT_SENSOR)]


@pytest.fixture(scope='module')
def nexus_capture(lab_raw, tmp_path_factory):
    d = tmp_path_factory.mktemp('nexus')
    write_nexus_capture(lab_raw, d / 'capture.csv', d / 'pulses.csv')
    return d / 'capture.csv', d / 'pulses.csv'


def test_a_nexus_capture_gives_the_jumps_of_the_bag(lab_recording, nexus_capture):
    capture, log = nexus_capture
    channels = NexusChannels(ANGLE_CHANNELS, 1.0, CURRENT_CHANNELS, 1.0 / CURRENT_SENSOR)
    rec = read_nexus_capture(capture, log, TRUTH, channels)
    assert rec.skipped == [] and len(rec.jumps) == len(lab_recording.jumps)
    for a, b in zip(rec.jumps, lab_recording.jumps, strict=True):
        assert a.pulse == b.pulse and a.t.size == b.t.size
        assert a.gamma == pytest.approx(b.gamma, abs=1e-6)  # 6 decimals in the file
        assert a.current == pytest.approx(b.current, abs=1e-5)
        assert a.theta0 == pytest.approx(b.theta0, abs=1e-5)
        assert (a.apex_dy, a.net_dx, a.net_dy) == pytest.approx((b.apex_dy, b.net_dx,
                                                                 b.net_dy), abs=1e-5)
    # Without Devices channels: the head only, the joints taken straight at rest.
    heads = read_nexus_capture(capture, log, TRUTH)
    assert [j.t.size for j in heads.jumps] == [0] * 4
    assert [j.apex_dy for j in heads.jumps] == pytest.approx([j.apex_dy for j in rec.jumps])


def test_calibrate_cli_fits_a_nexus_capture_with_its_pulse_log(nexus_capture, tmp_path):
    capture, log = nexus_capture
    out = tmp_path / 'cal'
    start = known_robot(tmp_path / 'known.yaml')  # C_y and stall torque known: slip fitted
    assert cli.main([str(capture), '--pulses', str(log), *CHANNEL_ARGS, '--params', start,
                     '--fit', 'slip', '--no-plots', '--out', str(out)]) == 0
    report = (out / 'report.txt').read_text()
    assert '4 jumps used, 0 skipped' in report and 'motor currents of 4 jumps' in report
    value = yaml.safe_load((out / cli.OVERLAY_NAME).read_text())['contact']['slip']
    lo, hi = (float(v) for v in value['source'].split('95% CI ')[1].split(' .. '))
    assert lo <= TRUTH.slip <= hi and value['value'] == pytest.approx(TRUTH.slip, rel=0.05)
    assert not (out / 'overlay.png').exists()


def test_bad_nexus_inputs_give_a_clear_error_and_write_nothing(lab_raw, nexus_capture,
                                                               tmp_path, capsys):
    capture, log = nexus_capture
    out = tmp_path / 'out'
    assert cli.main([str(capture), '--out', str(out)]) == 1
    assert 'a Nexus capture needs its pulse log: give --pulses' in capsys.readouterr().err
    assert cli.main([str(capture), '--pulses', str(tmp_path / 'nope.csv'),
                     '--out', str(out)]) == 1
    assert 'no such pulse log' in capsys.readouterr().err
    late = tmp_path / 'late.csv'  # the log in another clock: a minute late
    logged = read_pulse_log(log)
    write_pulse_log(late, [lp.pulse for lp in logged], [lp.start + 60.0 for lp in logged])
    assert cli.main([str(capture), '--pulses', str(late), '--out', str(out)]) == 1
    err = capsys.readouterr().err
    assert '4 of 4 pulses lie outside the capture' in err and '--pulse-time-offset' in err
    # ... which the offset puts right (read only: the fit is checked above)
    assert len(read_nexus_capture(capture, late, TRUTH, time_offset=-60.0).jumps) == 4
    no_head = tmp_path / 'no_head.csv'
    write_nexus_capture(lab_raw, no_head, None, markers=('toe1', 'toe2', 'toe3', 'toe4'))
    assert cli.main([str(no_head), '--pulses', str(log), '--out', str(out)]) == 1
    err = capsys.readouterr().err
    assert 'lack the head markers head1, head2, head3, head4' in err and 'toe1' in err
    assert cli.main([str(capture), '--pulses', str(log), '--angle-channels', 'J1', 'J2',
                     '--out', str(out)]) == 1
    assert "Devices channel 'J1' not found" in capsys.readouterr().err
    assert not out.exists()


def test_a_pulse_log_with_a_bad_row_names_the_line(tmp_path):
    log = tmp_path / 'pulses.csv'
    log.write_text('# lab log\nstart,gamma_max,omega_c,omega_e,rest_time\n'
                   '1.0,1.5,17.4,15.7,0.3\n2.0,1.5,abc,15.7,0.3\n')
    with pytest.raises(RecordingError, match=r'pulses.csv:4: omega_c .abc. is not a number'):
        read_pulse_log(log)
    log.write_text('start,gamma_max,omega_e,rest_time\n1.0,1.5,15.7,0.3\n')
    with pytest.raises(RecordingError, match='header lacks omega_c'):
        read_pulse_log(log)
    log.write_text('start,gamma_max,omega_c,omega_e,rest_time\n1.0,1.5,17.4,15.7,0.3\n'
                   '1.1,1.5,17.4,15.7,0.3\n')
    with pytest.raises(RecordingError, match='pulse 0 .* runs into pulse 1'):
        read_pulse_log(log)
