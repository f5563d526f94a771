"""Known jumps from the real trident_sim model, through Nexus CSV files and rosbag2 bags.

The sim's per-jump summary (apex rise, lateral displacement, net rise after slip, work,
efficiency) is the reference; the mocap pipeline sees only what a Vicon and the robot's
telemetry would record: 100 Hz markers in mm (noise, occlusions, dropped frames) and sampled
joint telemetry.
"""
from __future__ import annotations

import csv
import math
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from trident_common import names
from trident_common.names import absolute as topic  # bags: absolute names
from trident_common.pulse import Pulse
from trident_mocap.analysis import analyze, capture_from_nexus
from trident_mocap.analyze_cli import main as analyze_main
from trident_mocap.bagio import BagError, read_bag_capture, trident_typestore
from trident_mocap.markers import MarkerConfig, contract_markers
from trident_mocap.metrics import K_T_JOINT, MetricsParams, Telemetry
from trident_mocap.nexus import NexusDevices, NexusTrajectories, read_nexus, write_nexus
from trident_sim import model as sim_model
from trident_sim import params as sim_params

ROOT = pathlib.Path(__file__).resolve().parents[3]
RATE = 100.0  # [Hz] Vicon
TEL_RATE = 1000.0  # [Hz] joint telemetry (the backends' maximum telemetry_rate)
HOLD_AFTER = 0.6  # [s] the robot sits still after the last pulse while the capture runs on
SLIP = 0.005  # [m] docs/model.md#constants: the robot typically slips about 5 mm
ORIGIN = (0.4, -0.3, 0.2)  # [m] wall origin in the Vicon world
MM = 1e-3


class Recording:
    """A simulated climb sampled as the lab would record it."""

    def __init__(self, climb, params) -> None:
        s = climb.series
        self.climb, self.params = climb, params
        # np.interp with the event times repeated (pre/post slip) takes the right side of each.
        t_end = float(s.t[-1]) + HOLD_AFTER
        t_src = np.concatenate([s.t, [t_end]])

        def sample(values: np.ndarray, times: np.ndarray) -> np.ndarray:
            v = np.concatenate([values, values[-1:]])
            v = v.reshape(len(v), -1)
            return np.stack([np.interp(times, t_src, v[:, k]) for k in range(v.shape[1])], 1)

        self.t = np.arange(0.0, t_end, 1.0 / RATE)
        self.head = sample(s.head, self.t)
        self.theta1 = sample(s.theta[:, 0], self.t)[:, 0]
        self.tel_t = np.arange(0.0, t_end, 1.0 / TEL_RATE)
        zero_after = np.concatenate([s.gamma_dot, np.zeros((1, 2))])[:-1]
        self.gamma = sample(s.gamma, self.tel_t)
        self.gamma_dot = sample(zero_after, self.tel_t)
        self.torque = sample(s.tau, self.tel_t)
        self.current = self.torque / params.k_t

    def world_mm(self, seed: int = 0, noise: float = 0.05) -> np.ndarray:
        """Marker positions (N, 4, 3) in the Vicon world [mm] with Gaussian noise [mm]."""
        w = contract_markers(self.head, self.theta1, origin=ORIGIN) / MM
        return w + np.random.default_rng(seed).normal(0.0, noise, w.shape)

    def telemetry(self) -> Telemetry:
        return Telemetry.from_streams(self.tel_t, self.gamma, self.gamma_dot,
                                      torque=self.torque, current_t=self.tel_t,
                                      current=self.current)


@pytest.fixture(scope='module')
def recording() -> Recording:
    params = sim_params.load_params()
    deg = math.radians
    vertical = [Pulse(deg(90), deg(1000) * (1 if k % 2 else -1), deg(900), 0.1, id=k)
                for k in range(4)]
    # One lateral-left pulse: a second consecutive one comes out of the sim as a degenerate
    # ~0.5 mm hop that lifts off at its very start, too short for 100 Hz capture.
    lateral = [Pulse(deg(70), deg(1500), deg(900), 0.2, id=4)]
    climb = sim_model.simulate_climb(params, vertical + lateral, slip=SLIP)
    assert all(j.lifted_off for j in climb.jumps)
    return Recording(climb, params)


def _check_against_sim(jumps, rec: Recording, *, efficiency_rel: float | None = 0.03) -> None:
    assert len(jumps) == len(rec.climb.jumps)
    for jump, ref in zip(jumps, rec.climb.jumps, strict=True):
        assert jump.apex_rise == pytest.approx(ref.apex_dy, abs=1 * MM)
        assert jump.lateral_displacement == pytest.approx(ref.apex_dx, abs=1 * MM)
        assert jump.net_rise == pytest.approx(ref.net_dy, abs=1 * MM)
        assert jump.slip == pytest.approx(max(0.0, ref.apex_dy - ref.net_dy), abs=1 * MM)
        assert jump.liftoff_time == pytest.approx(ref.liftoff_time, abs=1.0 / RATE)
        assert jump.apex_time == pytest.approx(ref.apex_time, abs=1.0 / RATE)
        expected = 'right' if ref.apex_dx > 0 else 'left'
        assert jump.direction.name.lower() == expected
        if efficiency_rel is not None:
            assert jump.motor_work == pytest.approx(ref.work_signed, rel=efficiency_rel)
            assert jump.efficiency == pytest.approx(ref.efficiency, rel=efficiency_rel)
            assert jump.specific_resistance == pytest.approx(ref.specific_resistance,
                                                             rel=efficiency_rel)


def test_nexus_csv_of_a_simulated_climb_gives_the_sim_metrics(recording, tmp_path) -> None:
    world = recording.world_mm()
    n = len(recording.t)
    rng = np.random.default_rng(1)
    # Occlusions: single markers for 1-3 frames, also in flight; and two dropped frames.
    for start in rng.choice(np.arange(5, n - 5), size=25, replace=False):
        world[start:start + int(rng.integers(1, 4)), int(rng.integers(0, 4))] = np.nan
    keep = np.ones(n, bool)
    keep[[40, 41]] = False
    traj = NexusTrajectories(RATE, np.arange(n)[keep], np.zeros(keep.sum(), int),
                             list(names.HEAD_MARKERS), world[keep], subject='Trident')
    path = tmp_path / 'climb.csv'
    write_nexus(path, traj, sep=';', newline='\r\n', trailing_comma=True)
    capture = capture_from_nexus(read_nexus(path), MarkerConfig(origin=ORIGIN))
    capture.telemetry = recording.telemetry()
    analysis = analyze(capture, MetricsParams())
    _check_against_sim(analysis.jumps, recording)
    assert all(j.valid for j in analysis.jumps)
    assert sum(j.gap_frames for j in analysis.jumps) > 0
    assert analysis.summary['all']['jumps'] == len(recording.climb.jumps)
    left = [j.apex_rise for j in analysis.jumps if j.direction.name == 'LEFT']
    assert analysis.summary['left']['apex_rise'].mean == pytest.approx(np.mean(left))


def test_markers_alone_give_the_geometry_without_work(recording) -> None:
    world = recording.world_mm(seed=2)
    n = len(recording.t)
    traj = NexusTrajectories(RATE, np.arange(n), np.zeros(n, int), list(names.HEAD_MARKERS),
                             world)
    analysis = analyze(capture_from_nexus(traj, MarkerConfig(origin=ORIGIN)), MetricsParams())
    _check_against_sim(analysis.jumps, recording, efficiency_rel=None)
    assert all(math.isnan(j.motor_work) for j in analysis.jumps)


def test_long_occlusion_flags_the_jump_and_keeps_it_out_of_the_summary(recording) -> None:
    world = recording.world_mm(seed=3)
    n = len(recording.t)
    apex = int(round(recording.climb.jumps[2].apex_time * RATE))
    world[apex - 12:apex + 2] = np.nan  # 14 frames, past the 10-frame interpolation bound
    traj = NexusTrajectories(RATE, np.arange(n), np.zeros(n, int), list(names.HEAD_MARKERS),
                             world)
    analysis = analyze(capture_from_nexus(traj, MarkerConfig(origin=ORIGIN)), MetricsParams())
    flagged = [j for j in analysis.jumps if not j.valid]
    assert len(flagged) == 1 and flagged[0].gap_frames >= 14
    assert analysis.summary['all']['flagged'] == 1
    assert analysis.summary['all']['jumps'] == len(analysis.jumps) - 1
    valid = [j.net_rise for j in analysis.jumps if j.valid]
    assert analysis.summary['all']['net_rise'].mean == pytest.approx(np.mean(valid))


# Single-marker occlusions (frame offset from the apex frame, frames, marker) placed on the
# apex frames. Each gap alone leaves three markers for the rigid fit; overlapping ones leave
# two, so that frame is interpolated: on the apex itself, or on the re-attachment just after.
APEX_GAPS = [
    ((0, 1, 1),),
    ((0, 2, 0),),
    ((1, 2, 2),),
    ((0, 2, 1), (1, 2, 3)),  # frame apex + 1 interpolated across the re-attachment
    ((1, 2, 0), (1, 2, 1)),  # apex + 1 and + 2 interpolated
    ((-1, 2, 1), (0, 2, 3)),  # the apex frame interpolated
]


@pytest.mark.parametrize('gaps', APEX_GAPS)
def test_short_gaps_on_the_apex_frames_leave_the_lateral_displacement(recording, gaps) -> None:
    """Lateral displacement within 0.3 mm of the gap-free result (every jump here is lateral).

    The head moves sideways about 2 mm per frame up to the re-attachment, so a bias from
    interpolated samples near the apex (a line from the last flight sample to the held
    position) shows as a mm-sized error; the gap-free run is the reference.
    """
    world = recording.world_mm(seed=5)
    n = len(recording.t)

    def run(w: np.ndarray) -> list:
        traj = NexusTrajectories(RATE, np.arange(n), np.zeros(n, int),
                                 list(names.HEAD_MARKERS), w)
        return analyze(capture_from_nexus(traj, MarkerConfig(origin=ORIGIN)),
                       MetricsParams()).jumps

    clean = run(world)
    assert min(abs(j.lateral_displacement) for j in clean) > 50 * MM
    gapped = world.copy()
    for jump in clean:
        for offset, length, marker in gaps:
            first = jump.apex_frame + offset
            gapped[first:first + length, marker] = np.nan
    for got, ref in zip(run(gapped), clean, strict=True):
        assert got.lateral_displacement == pytest.approx(ref.lateral_displacement, abs=0.3 * MM)
        assert got.apex_time == pytest.approx(ref.apex_time, abs=1.5 / RATE)
        assert got.net_rise == pytest.approx(ref.net_rise, abs=0.25 * MM)


def _devices(rec: Recording, current_scale: float) -> NexusDevices:
    """The lab's analog channels at 1 kHz, as Nexus writes them under the 100 Hz frames.

    Currents through a sensor of ``1 / current_scale`` V/A, joint angles in deg, the supply
    voltage, and spare channels that make the section 16 columns wide (the Trajectories
    section of four markers has 14), so an Excel re-save pads every Trajectories row.
    """
    k = np.arange(len(rec.tel_t))
    spare = np.zeros((len(k), 9))
    values = np.column_stack([rec.current / current_scale, np.degrees(rec.gamma),
                              np.full(len(k), 11.0), spare])
    channels = ['I1', 'I2', 'gamma1', 'gamma2', 'Vbus'] + [f'AI{j}' for j in range(9)]
    groups = ['Teensy - Current'] * 2 + ['Teensy - Angle'] * 2 + ['Teensy - Supply'] + [
        'Spare - Voltage'] * 9
    units = ['V', 'V', 'deg', 'deg', 'V'] + ['V'] * 9
    return NexusDevices(TEL_RATE, k // 10, k % 10, channels, groups, units, values)


def test_devices_currents_give_the_motor_work_of_an_excel_resaved_file(recording,
                                                                       tmp_path) -> None:
    """No bag: motor work and efficiency from the Devices currents and angles of the sim jumps.

    The file is what a European-locale Excel writes: ``;`` separators, decimal commas, CRLF,
    and every row padded to the 16-column Devices section. The reference is the sim's own
    work and efficiency per jump; 1 kHz sampling keeps the trapezoid within 3 %.
    """
    scale = 2.5  # [A/V]
    n = len(recording.t)
    traj = NexusTrajectories(RATE, np.arange(n), np.zeros(n, int), list(names.HEAD_MARKERS),
                             recording.world_mm(seed=6), subject='Trident')
    path = tmp_path / 'resaved.csv'
    write_nexus(path, traj, sep=';', newline='\r\n', devices=_devices(recording, scale),
                pad=True)
    lines = path.read_text().splitlines()
    assert {line.count(';') for line in lines} == {15}
    k_t = recording.params.k_t
    assert k_t == pytest.approx(K_T_JOINT, rel=0.05)  # the sim's motor is the robot's motor
    out = tmp_path / 'out'
    code = analyze_main([str(path), '--out', str(out), '--origin', *map(str, ORIGIN),
                         '--no-plots', '--current-channels', 'I1', 'Teensy - Current:I2',
                         '--current-scale', str(scale), '--angle-channels', 'gamma1', 'gamma2',
                         '--k-t', str(k_t)])
    assert code == 0
    with open(out / 'jumps.csv') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(recording.climb.jumps)
    for row, ref in zip(rows, recording.climb.jumps, strict=True):
        assert float(row['motor_work_J']) == pytest.approx(ref.work_signed, rel=0.03)
        assert float(row['efficiency']) == pytest.approx(ref.efficiency, rel=0.03)
        assert float(row['apex_rise_m']) == pytest.approx(ref.apex_dy, abs=1 * MM)


def test_devices_channel_errors_name_the_channel(recording, tmp_path, capsys) -> None:
    n = len(recording.t)
    traj = NexusTrajectories(RATE, np.arange(n), np.zeros(n, int), list(names.HEAD_MARKERS),
                             recording.world_mm())
    path = tmp_path / 'capture.csv'
    write_nexus(path, traj, devices=_devices(recording, 1.0))
    base = [str(path), '--no-plots', '--out', str(tmp_path / 'out'), '--origin',
            *map(str, ORIGIN)]
    assert analyze_main(base + ['--current-channels', 'I1', 'I9', '--angle-channels',
                                'gamma1', 'gamma2']) == 2
    assert "Devices channel 'I9' not found" in capsys.readouterr().err
    assert analyze_main(base + ['--current-channels', 'I1', 'I2']) == 2
    assert 'needs --angle-channels' in capsys.readouterr().err
    assert analyze_main(base + ['--current-channels', 'I1', 'I2', '--angle-channels',
                                'gamma1', 'Vbus', '--angle-scale', '0']) == 2
    assert 'angle scale 0.0' in capsys.readouterr().err


def _write_bag(rec: Recording, path: pathlib.Path, storage: StoragePlugin) -> None:
    """Write markers (world, m; occlusions as zeros, out of order) and telemetry to a bag."""
    ts = trident_typestore()
    MarkerSet = ts.types['trident_msgs/msg/MarkerSet']
    MotorState = ts.types['trident_msgs/msg/MotorState']
    JointState = ts.types['sensor_msgs/msg/JointState']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    Point = ts.types['geometry_msgs/msg/Point']

    def header(t: float, frame: str = '') -> object:
        ns = int(round(t * 1e9))
        return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    world = rec.world_mm(seed=4) * MM
    occluded = np.zeros(world.shape[:2], bool)
    occluded[[30, 31, 95, 150], 2] = True
    world[occluded] = 0.0  # what several Vicon drivers publish
    order = np.arange(len(rec.t))
    order[[60, 61]] = order[[61, 60]]  # two frames delivered out of order
    with Writer(path, version=9, storage_plugin=storage) as writer:
        c_mk = writer.add_connection(topic(names.MOCAP_MARKERS), MarkerSet.__msgtype__,
                                     typestore=ts)
        c_js = writer.add_connection(topic(names.JOINT_STATES), JointState.__msgtype__,
                                     typestore=ts)
        c_ms = writer.add_connection(topic(names.MOTOR_STATE), MotorState.__msgtype__,
                                     typestore=ts)
        for k, i in enumerate(order):  # log time in delivery order
            msg = MarkerSet(header=header(rec.t[i], names.FRAME_WORLD), frame_number=int(i),
                            names=list(names.HEAD_MARKERS),
                            positions=[Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                                       for p in world[i]], occluded=occluded[i].copy())
            writer.write(c_mk, int(rec.t[k] * 1e9) + 1,
                         ts.serialize_cdr(msg, MarkerSet.__msgtype__))
        for k in range(0, len(rec.tel_t), 5):  # 200 Hz, the backends' default rate
            t = rec.tel_t[k]
            js = JointState(header=header(t), name=list(names.JOINT_NAMES),
                            position=rec.gamma[k].copy(), velocity=rec.gamma_dot[k].copy(),
                            effort=rec.torque[k].copy())
            ms = MotorState(header=header(t), current=rec.current[k].copy(),
                            duty=np.zeros(2), torque=rec.torque[k].copy(), bus_voltage=11.0,
                            enabled=True, estop=False)
            writer.write(c_js, int(t * 1e9), ts.serialize_cdr(js, JointState.__msgtype__))
            writer.write(c_ms, int(t * 1e9), ts.serialize_cdr(ms, MotorState.__msgtype__))


@pytest.mark.parametrize('storage', [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_bag_of_a_simulated_climb_gives_the_sim_metrics(recording, tmp_path, storage) -> None:
    bag = tmp_path / 'climb_bag'
    _write_bag(recording, bag, storage)
    capture = read_bag_capture(bag, MarkerConfig(origin=ORIGIN))
    assert capture.track.reordered == 1
    analysis = analyze(capture, MetricsParams())
    # 200 Hz telemetry: trapezoidal work over the sharp torque steps comes out ~9 % low.
    _check_against_sim(analysis.jumps, recording, efficiency_rel=None)
    for jump, ref in zip(analysis.jumps, recording.climb.jumps, strict=True):
        assert jump.motor_work == pytest.approx(ref.work_signed, rel=0.15)


@pytest.mark.integration  # runs the installed executable as a process
def test_analyze_cli_writes_table_summary_and_plots(recording, tmp_path) -> None:
    bag = tmp_path / 'bag'
    _write_bag(recording, bag, StoragePlugin.MCAP)
    out = tmp_path / 'out'
    exe = ROOT / 'install' / 'trident_mocap' / 'lib' / 'trident_mocap' / 'analyze'
    proc = subprocess.run([sys.executable, str(exe), str(bag), '--out', str(out),
                           '--origin', *map(str, ORIGIN)], capture_output=True, text=True,
                          timeout=120, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr
    assert '[left]' in proc.stdout and '[right]' in proc.stdout
    with open(out / 'jumps.csv') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(recording.climb.jumps)
    for row, ref in zip(rows, recording.climb.jumps, strict=True):
        assert float(row['apex_rise_m']) == pytest.approx(ref.apex_dy, abs=1 * MM)
        assert float(row['net_rise_m']) == pytest.approx(ref.net_dy, abs=1 * MM)
        assert row['valid'] == 'True'
    with open(out / 'summary.csv') as f:
        summary = {(r['group'], r['metric']): r for r in csv.DictReader(f)}
    assert int(summary[('left', 'apex_rise_m')]['n']) == sum(
        1 for j in recording.climb.jumps if j.apex_dx < 0)
    for png in ('head_path.png', 'displacement.png'):
        assert (out / png).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.integration  # runs the installed executable as a process
def test_analyze_cli_reports_a_malformed_file(tmp_path) -> None:
    bad = tmp_path / 'bad.csv'
    bad.write_text('Trajectories\n100\n,,T:head1,,\nFrame,Sub Frame,X,Y,Z\n'
                   ',,mm,mm,mm\n1,0,a,2,3\n')
    exe = ROOT / 'install' / 'trident_mocap' / 'lib' / 'trident_mocap' / 'analyze'
    proc = subprocess.run([sys.executable, str(exe), str(bad)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert 'bad.csv:6: expected a number in column 3' in proc.stderr


def test_missing_bag_is_reported(tmp_path) -> None:
    with pytest.raises(BagError, match='no such bag directory'):
        read_bag_capture(tmp_path / 'nothing', MarkerConfig())


def test_bag_with_only_head_pose_is_analysed(recording, tmp_path) -> None:
    ts = trident_typestore()
    PoseStamped = ts.types['geometry_msgs/msg/PoseStamped']
    Pose = ts.types['geometry_msgs/msg/Pose']
    Point = ts.types['geometry_msgs/msg/Point']
    Quaternion = ts.types['geometry_msgs/msg/Quaternion']
    Header = ts.types['std_msgs/msg/Header']
    Time = ts.types['builtin_interfaces/msg/Time']
    bag = tmp_path / 'pose_bag'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic(names.HEAD_POSE), PoseStamped.__msgtype__, typestore=ts)
        for t, (x, y), th in zip(recording.t, recording.head, recording.theta1, strict=True):
            ns = int(round((t + 5.0) * 1e9))
            msg = PoseStamped(
                header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9),
                              frame_id=names.FRAME_WALL),
                pose=Pose(position=Point(x=float(x), y=float(y), z=0.0),
                          orientation=Quaternion(x=0.0, y=0.0, z=math.sin(th / 2),
                                                 w=math.cos(th / 2))))
            writer.write(conn, ns, ts.serialize_cdr(msg, PoseStamped.__msgtype__))
    capture = read_bag_capture(bag, MarkerConfig())
    np.testing.assert_allclose(capture.track.heading[:5], recording.theta1[:5], atol=1e-9)
    analysis = analyze(capture, MetricsParams())
    for jump, ref in zip(analysis.jumps, recording.climb.jumps, strict=True):
        assert jump.apex_rise == pytest.approx(ref.apex_dy, abs=1 * MM)
        assert jump.net_rise == pytest.approx(ref.net_dy, abs=1 * MM)
        assert jump.liftoff_time == pytest.approx(ref.liftoff_time + 5.0, abs=1.0 / RATE)
        assert math.isnan(jump.motor_work)


def test_bag_without_mocap_topics_is_refused(tmp_path) -> None:
    ts = trident_typestore()
    bag = tmp_path / 'empty_bag'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection(topic(names.JOINT_STATES), 'sensor_msgs/msg/JointState',
                              typestore=ts)
    with pytest.raises(BagError, match='neither /trident/mocap/markers nor /trident/head_pose'):
        read_bag_capture(bag, MarkerConfig())


def test_a_calibrated_wall_file_replaces_the_hand_typed_origin(recording, tmp_path) -> None:
    """A climb on a wall turned 3 deg in the Vicon world, tilted 18 deg: calibrate_wall from a
    capture of the wall markers, then analyze --wall gives the sim's jumps."""
    from trident_mocap.calibrate_wall_cli import main as calibrate_main

    tilt, yaw, origin = math.radians(18.0), math.radians(3.0), np.array([0.9, 2.1, 0.05])
    wall_markers = {'wall_origin': (0.0, 0.0), 'wall_x': (0.6, 0.0), 'wall_y': (0.0, 0.7)}
    rng = np.random.default_rng(3)
    flat = np.array([(*p, 0.0) for p in wall_markers.values()])
    world = np.stack([flat @ _rotation(tilt, yaw).T + origin] * 100) + rng.normal(
        0.0, 2e-4, (100, 3, 3))
    capture = tmp_path / 'wall.csv'
    write_nexus(capture, NexusTrajectories(RATE, np.arange(100), np.zeros(100, int),
                                           list(wall_markers), world / MM, subject='Wall'))
    wall_file = tmp_path / 'lab_wall.yaml'
    assert calibrate_main(['--nexus', str(capture), '--out', str(wall_file)]) == 0
    head = contract_markers(recording.head, recording.theta1, alpha=tilt, yaw=yaw,
                            origin=origin) / MM
    n = len(recording.t)
    climb = tmp_path / 'climb.csv'
    write_nexus(climb, NexusTrajectories(RATE, np.arange(n), np.zeros(n, int),
                                         list(names.HEAD_MARKERS), head, subject='Trident'))
    out = tmp_path / 'out'
    assert analyze_main([str(climb), '--wall', str(wall_file), '--out', str(out),
                         '--no-plots', '--no-telemetry']) == 0
    with open(out / 'jumps.csv') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(recording.climb.jumps)
    for row, ref in zip(rows, recording.climb.jumps, strict=True):
        assert float(row['apex_rise_m']) == pytest.approx(ref.apex_dy, abs=1 * MM)
        assert float(row['lateral_displacement_m']) == pytest.approx(ref.apex_dx, abs=1 * MM)
        assert float(row['net_rise_m']) == pytest.approx(ref.net_dy, abs=1 * MM)
        start = float(row['liftoff_time_s']) - 1.0 / RATE  # in stance: where on the wall,
        # what the calibrated origin and yaw decide (the rises above are differences)
        for k, axis in enumerate(('start_x_m', 'start_y_m')):
            expected = np.interp(start, recording.t, recording.head[:, k])
            assert float(row[axis]) == pytest.approx(expected, abs=1 * MM)


def _rotation(tilt: float, yaw: float) -> np.ndarray:
    """The wall axes in world for tilt and yaw (docs/frames.md#wall-in-world), by hand."""
    s, c, cy, sy = math.sin(tilt), math.cos(tilt), math.cos(yaw), math.sin(yaw)
    return np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[1.0, 0.0, 0.0], [0.0, s, -c], [0.0, c, s]])
