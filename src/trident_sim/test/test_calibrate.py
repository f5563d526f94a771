"""Calibration from recorded jumps: recordings made by the model with known altered parameters."""
from __future__ import annotations

from dataclasses import replace
import math
import pathlib

import numpy as np
import pytest

from trident_common import names
from trident_common.pulse import Pulse
from trident_sim.params import ParamError, RobotParams, load_params
from trident_sim.studies import calibrate as cli
from trident_sim.studies.identify import FitError, calibrate
from trident_sim.studies.recordings import RecordingError, _typestore, read_bag
from trident_sim.studies.synthetic import lab_pulses, record_jumps, recording_from_raw

BASE = RobotParams()
# The lab's robot: stickier spines, more slip, a weaker motor (issue 17).
TRUTH = replace(BASE, c_y=1.5 * BASE.c_y, slip=0.007, tau_stall=0.85 * BASE.tau_stall)
TRUE = {'c_y': TRUTH.c_y, 'slip': TRUTH.slip, 'stall_scale': 0.85}
BAG_TRUTH = replace(BASE, c_y=TRUTH.c_y, slip=TRUTH.slip)  # what the bag tests fit


def recording(n, seed, params=TRUTH, pulses=None):
    raw = record_jumps(params, pulses or lab_pulses(n), np.random.default_rng(seed))
    return raw, recording_from_raw(raw, params)


def test_altered_parameters_are_recovered_within_their_intervals():
    _, rec = recording(12, seed=3)
    assert len(rec.jumps) == 12 and rec.skipped == []
    cal = calibrate(BASE, rec.jumps, ('c_y', 'slip', 'stall_scale'))
    assert cal.cost_after < 0.2 * cal.cost_before
    assert cal.warnings == [] and cal.not_identifiable == []
    for k, name in enumerate(cal.names):
        lo, hi = cal.ci95[k]
        assert lo <= TRUE[name] <= hi, (name, cal.estimate[k], lo, hi)
        assert hi - lo < 0.1 * TRUE[name], (name, lo, hi)  # informative, not just wide
    # The fitted robot reproduces the jumps to the noise level.
    assert max(r.joint_rms for r in cal.after) < 0.004
    assert max(abs(r.net_dy) for r in cal.after) < 0.0015


def test_intervals_cover_the_truth_at_about_their_nominal_rate():
    truth = replace(BASE, c_y=TRUTH.c_y, slip=TRUTH.slip)  # the fit can reach it exactly
    hits, total = 0, 0
    for seed in range(5):
        _, rec = recording(5, seed=100 + seed, params=truth)
        cal = calibrate(BASE, rec.jumps, ('c_y', 'slip'))
        for k, name in enumerate(cal.names):
            lo, hi = cal.ci95[k]
            hits += lo <= TRUE[name] <= hi
            total += 1
    # Nominal 95%: of 10 intervals, 3 or more miss with probability ~0.01 if the intervals
    # are right; intervals half as wide as they should be miss ~30% each (7 hits expected).
    assert hits >= total - 2, (hits, total)


def test_a_parameter_the_jumps_cannot_identify_is_flagged_not_given_a_tight_interval():
    # Lateral pulses never reach the joint stops: its stiffness has no effect on them.
    lateral = [Pulse(50 * math.pi / 180, s * 2000 * math.pi / 180, 900 * math.pi / 180, 0.3,
                     id=k) for k, s in enumerate((1, -1, 1, -1))]
    _, rec = recording(0, seed=5, pulses=lateral)
    cal = calibrate(BASE, rec.jumps, ('slip', 'stop_stiffness'))
    assert cal.not_identifiable == ['stop_stiffness']
    assert any('stop_stiffness is not identifiable' in w for w in cal.warnings)
    k = cal.names.index('stop_stiffness')
    assert math.isinf(cal.std[k])
    text = cli.overlay_yaml(cal, ['lab.bag'], '75:1')
    assert 'stop_stiffness: not identifiable' in text and '\n  stop_stiffness:' not in text


def test_unknown_parameter_and_too_few_jumps_are_refused():
    _, rec = recording(2, seed=1)
    with pytest.raises(ParamError, match='cannot fit c_z'):
        calibrate(BASE, rec.jumps, ('c_z',))
    with pytest.raises(ParamError, match='at least 3'):
        calibrate(BASE, rec.jumps, ('slip',))


def test_a_fit_that_does_not_converge_raises():
    _, rec = recording(4, seed=1)
    with pytest.raises(FitError, match='did not converge'):
        calibrate(BASE, rec.jumps, ('c_y', 'stall_scale'), max_evaluations=2)


# -- bags -----------------------------------------------------------------------------------
def write_bag(path: pathlib.Path, raw, *, drop_topic: str | None = None,
              gap: tuple[float, float] | None = None) -> None:
    """Write a rosbag2 bag (MCAP) of a raw recording as the stack's recorder would."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _typestore()
    T = store.types

    def header(t):
        sec = int(math.floor(t))
        return T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=sec, nanosec=int(round((t - sec) * 1e9))), frame_id='')

    epoch = 1000.0  # [s] bag time of the recording's t = 0
    rows = []
    for k, (pulse, t0) in enumerate(zip(raw.pulses, raw.starts, strict=True)):
        rows.append((names.GAIT_PULSE, 'trident_msgs/msg/GaitPulse', t0 - 0.01, T[
            'trident_msgs/msg/GaitPulse'](header=header(epoch + t0 - 0.01), id=k,
                                          gamma_max=pulse.gamma_max, omega_c=pulse.omega_c,
                                          omega_e=pulse.omega_e, rest_time=pulse.rest_time)))
        for state, t in ((1, t0), (4, t0 + pulse.gamma_max / abs(pulse.omega_c)
                                   + pulse.gamma_max / pulse.omega_e + pulse.rest_time)):
            rows.append((names.PULSE_STATUS, 'trident_msgs/msg/PulseStatus', t, T[
                'trident_msgs/msg/PulseStatus'](header=header(epoch + t), id=k, state=state,
                                                reason='')))
    for t, g in zip(raw.t_joint, raw.gamma, strict=True):
        if gap and gap[0] <= t < gap[1]:
            continue
        rows.append((names.JOINT_STATES, 'sensor_msgs/msg/JointState', t, T[
            'sensor_msgs/msg/JointState'](header=header(epoch + t), name=['joint1', 'joint2'],
                                          position=np.array(g), velocity=np.zeros(2),
                                          effort=np.zeros(2))))
    for n, (t, world) in enumerate(zip(raw.t_marker, raw.markers, strict=True)):
        rows.append((names.MOCAP_MARKERS, 'trident_msgs/msg/MarkerSet', t, T[
            'trident_msgs/msg/MarkerSet'](header=header(epoch + t), frame_number=n,
                                          names=['head1', 'head2', 'head3', 'head4'],
                                          positions=[T['geometry_msgs/msg/Point'](
                                              x=p[0], y=p[1], z=p[2]) for p in world],
                                          occluded=np.zeros(4, bool))))
    rows = [r for r in rows if r[0] != drop_topic]
    rows.sort(key=lambda r: r[2])
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for topic, msgtype, t, msg in rows:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], int((epoch + t) * 1e9),
                         store.serialize_cdr(msg, msgtype))


@pytest.fixture(scope='module')
def raw_bag(tmp_path_factory):
    raw, rec = recording(6, seed=11, params=BAG_TRUTH)
    path = tmp_path_factory.mktemp('bags') / 'lab'
    write_bag(path, raw)
    return raw, rec, path


def test_bag_read_back_gives_the_same_jumps(raw_bag):
    _, rec, path = raw_bag
    back = read_bag(path, BAG_TRUTH)
    assert len(back.jumps) == len(rec.jumps) and back.skipped == []
    for a, b in zip(back.jumps, rec.jumps, strict=True):
        assert a.pulse.gamma_max == b.pulse.gamma_max and a.t.size == b.t.size
        assert a.gamma == pytest.approx(b.gamma, abs=1e-9)
        assert (a.apex_dy, a.net_dx, a.net_dy) == pytest.approx((b.apex_dy, b.net_dx,
                                                                 b.net_dy), abs=2e-5)


def test_calibrate_cli_writes_report_plots_and_an_overlay_the_studies_load(raw_bag, tmp_path,
                                                                           capsys):
    _, _, path = raw_bag
    out = tmp_path / 'cal'
    assert cli.main([str(path), '--fit', 'slip,c_y', '--out', str(out)]) == 0
    for name in ('report.txt', 'residuals.csv', 'overlay.png', cli.OVERLAY_NAME):
        assert (out / name).stat().st_size > 0, name
    report = (out / 'report.txt').read_text()
    assert '95% CI' in report and 'correlation' in report and '6 jumps used' in report
    overlay = (out / cli.OVERLAY_NAME).read_text()
    assert f'calibrated from {path} on' in overlay
    calibrated = load_params(str(out / cli.OVERLAY_NAME))
    assert calibrated.slip == pytest.approx(TRUTH.slip, abs=1e-3)
    assert calibrated.c_y == pytest.approx(TRUTH.c_y, rel=0.03)
    assert calibrated.kp == BASE.kp and calibrated.tau_stall == BASE.tau_stall  # not fitted
    assert 'params_file:=' in capsys.readouterr().out


def test_bad_bags_give_a_clear_error_and_write_nothing(raw_bag, tmp_path, capsys):
    raw, _, _ = raw_bag
    no_markers = tmp_path / 'no_markers'
    write_bag(no_markers, raw, drop_topic=names.MOCAP_MARKERS)
    out = tmp_path / 'out'
    assert cli.main([str(no_markers), '--out', str(out)]) == 1
    assert f'lacks {names.MOCAP_MARKERS}' in capsys.readouterr().err
    assert cli.main([str(tmp_path / 'missing'), '--out', str(out)]) == 1
    assert 'no such bag' in capsys.readouterr().err
    assert cli.main([str(raw_bag[2]), '--fit', 'c_z', '--out', str(out)]) == 1
    assert 'cannot fit c_z' in capsys.readouterr().err
    assert cli.main([str(raw_bag[2]), '--fit', 'c_y,stall_scale', '--max-evaluations', '2',
                     '--out', str(out)]) == 3
    assert 'nothing written' in capsys.readouterr().err
    assert not out.exists()


def test_jumps_with_gaps_are_skipped_and_counted(raw_bag, tmp_path):
    raw, _, _ = raw_bag
    t0 = raw.starts[1]
    holed = tmp_path / 'holed'
    write_bag(holed, raw, gap=(t0 + 0.05, t0 + 0.09))  # 40 ms without joint samples
    rec = read_bag(holed, BAG_TRUTH)
    assert len(rec.jumps) == 5 and len(rec.skipped) == 1
    assert 'pulse 1: joint samples have a' in rec.skipped[0] and 'gap' in rec.skipped[0]
    with pytest.raises(RecordingError, match='need at least 8'):
        rec.require(8)
