"""Wall calibration: a known wall recovered from synthetic markers, the refusals, the CLI."""
from __future__ import annotations

import math
import pathlib
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
import yaml

from trident_common.frames import wall_rotation
from trident_common.nexus import NexusTrajectories, write_nexus
from trident_common.robot import load_robot, load_wall
from trident_mocap.calibrate_wall_cli import main
from trident_mocap.markers import MarkerConfig, head_from_markers
from trident_mocap.wall_calibration import (
    CalibrationConfig,
    WallCalibrationError,
    calibrate,
    format_wall_file,
)

TILT = math.radians(17.3)  # a wall not at the packaged 20 deg, turned and away from the origin
YAW = math.radians(4.2)
ORIGIN = np.array([0.512, 1.734, 0.061])
HEIGHT = 0.0095  # [m] marker centre above the surface (14 mm marker on a 2.5 mm base)
# wall-frame marker positions [m]: origin, +x, +y, then a wand's further points
WALL_POINTS = {'wall_origin': (0.0, 0.0), 'wall_x': (0.8, 0.01), 'wall_y': (-0.02, 0.9),
               'wand1': (0.4, 0.3), 'wand2': (0.7, 0.8), 'wand3': (-0.2, 0.5)}
WAND = ('wand1', 'wand2', 'wand3')


def true_rotation(tilt: float = TILT, yaw: float = YAW) -> np.ndarray:
    """The wall axes in world, built independently of trident_common.frames (scipy, extrinsic).

    docs/frames.md: pi/2 - tilt about world x, then yaw about world z.
    """
    return Rotation.from_euler('xz', [0.5 * math.pi - tilt, yaw]).as_matrix()


def world_markers(points: dict[str, tuple[float, float]] = WALL_POINTS, *, tilt: float = TILT,
                  yaw: float = YAW, origin: np.ndarray = ORIGIN, height: float = HEIGHT,
                  frames: int = 200, noise: float = 3e-4, seed: int = 1,
                  lift: dict[str, float] | None = None) -> tuple[list[str], np.ndarray]:
    """Return labels and (frames, M, 3) world positions [m] with noise and a few occlusions."""
    rng = np.random.default_rng(seed)
    names = list(points)
    wall = np.array([(*points[n], height + (lift or {}).get(n, 0.0)) for n in names])
    world = wall @ true_rotation(tilt, yaw).T + origin
    out = world + rng.normal(0.0, noise, (frames, len(names), 3))
    out[rng.random((frames, len(names))) < 0.05] = np.nan  # occluded now and then
    return names, out


def rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    """Return the angle of the rotation between ``a`` and ``b`` [rad]."""
    return float(Rotation.from_matrix(a.T @ b).magnitude())


def test_a_known_wall_is_recovered_within_half_a_millimetre_and_a_tenth_of_a_degree():
    names, positions = world_markers()
    config = CalibrationConfig(plane_markers=WAND, marker_height=HEIGHT)
    cal = calibrate(names, positions, config)
    assert np.linalg.norm(np.array(cal.wall.origin) - ORIGIN) < 5e-4
    assert rotation_error(wall_rotation(cal.wall.tilt, cal.wall.yaw), true_rotation()) < \
        math.radians(0.1)
    assert cal.wall.tilt == pytest.approx(TILT, abs=math.radians(0.1))
    assert cal.wall.yaw == pytest.approx(YAW, abs=math.radians(0.1))
    # residuals: the noise averaged over ~190 frames, and the markers where they were put
    assert cal.rms_residual < 1e-4
    assert cal.jitter == pytest.approx(math.sqrt(3) * 3e-4, rel=0.2)
    np.testing.assert_allclose(cal.in_wall()[:, :2], list(WALL_POINTS.values()), atol=5e-4)
    np.testing.assert_allclose(cal.in_wall()[:, 2], HEIGHT, atol=5e-4)
    assert math.degrees(cal.x_angle) == pytest.approx(math.degrees(math.atan2(0.01, 0.8)),
                                                      abs=0.1)
    assert math.degrees(cal.y_angle) == pytest.approx(math.degrees(math.atan2(0.02, 0.9)),
                                                      abs=0.1)


def test_three_markers_alone_give_the_wall():
    names, positions = world_markers({k: WALL_POINTS[k] for k in ('wall_origin', 'wall_x',
                                                                  'wall_y')}, height=0.0)
    cal = calibrate(names, positions)
    assert np.linalg.norm(np.array(cal.wall.origin) - ORIGIN) < 5e-4
    assert rotation_error(cal.rotation, true_rotation()) < math.radians(0.1)


def test_a_vertical_wall_square_to_the_mocap_world_is_the_identity_yaw():
    names, positions = world_markers(tilt=0.0, yaw=0.0, origin=np.zeros(3), noise=0.0)
    cal = calibrate(names, positions, CalibrationConfig(plane_markers=WAND,
                                                        marker_height=HEIGHT))
    assert cal.wall.tilt == pytest.approx(0.0, abs=1e-12)
    assert cal.wall.yaw == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(cal.wall.origin, 0.0, atol=1e-12)


@pytest.mark.parametrize('change, match', [
    ({'points': {'wall_origin': (0.0, 0.0), 'wall_x': (0.05, 0.0), 'wall_y': (0.0, 0.9)}},
     r"markers 'wall_origin' and 'wall_x' are 50\.0 mm apart \(min 100 mm\): too close"),
    ({'points': {'wall_origin': (0.0, 0.0), 'wall_x': (0.8, 0.0), 'wall_y': (0.5, 0.0)}},
     r'nearly on one line \(angle 0\.0 deg at the origin, needs 30\.\.150 deg\)'),
    ({'lift': {'wand2': 0.012}, 'wand': True},
     r"markers not coplanar: 'wand2' is \+\d+\.\d mm off the plane of the others \(max 2 mm\)"),
    ({'points': {'wall_origin': (0.0, 0.0), 'wall_x': (-0.8, 0.0), 'wall_y': (0.0, 0.9)}},
     r"the wall leans toward the observer .* or 'wall_x' is left of 'wall_origin'"),
    ({'points': {'wall_origin': (0.0, 0.0), 'wall_x': (0.8, 0.3), 'wall_y': (0.0, 0.9)}},
     r"marker 'wall_x' is \+20\.6 deg off wall \+x \(level, to the right\)"),
    ({'tilt': math.radians(88.0)}, r'a floor, not a wall'),
])
def test_markers_that_give_no_wall_are_refused_with_the_reason(change, match):
    names, positions = world_markers(change.get('points', WALL_POINTS),
                                     tilt=change.get('tilt', TILT), lift=change.get('lift'))
    plane = WAND if change.get('wand') else ()
    if 'points' in change:
        keep = [i for i, n in enumerate(names) if n in change['points']]
        names, positions = [names[i] for i in keep], positions[:, keep]
    with pytest.raises(WallCalibrationError, match=match):
        calibrate(names, positions, CalibrationConfig(plane_markers=plane))


def test_a_missing_a_hidden_and_a_moving_marker_are_refused_by_name():
    names, positions = world_markers()
    with pytest.raises(WallCalibrationError, match=r"marker 'wall_z' not in the capture "
                       r'\(it has wall_origin, wall_x, .*\): name the wall markers'):
        calibrate(names, positions, CalibrationConfig(y_marker='wall_z'))
    hidden = positions.copy()
    hidden[5:, 1] = np.nan
    with pytest.raises(WallCalibrationError, match=r"marker 'wall_x' seen in [0-5] of 200 "
                       r'frames \(needs 10\)'):
        calibrate(names, hidden)
    moving = positions.copy()
    moving[100:, 2, 0] += 0.01  # 10 mm along world x half-way through
    with pytest.raises(WallCalibrationError, match=r"marker 'wall_y' scatters 5\.\d mm RMS "
                       r'over the capture \(max 2 mm\): it moved'):
        calibrate(names, moving)
    with pytest.raises(WallCalibrationError, match='each may be named only once'):
        CalibrationConfig(plane_markers=('wall_x',))


def test_the_wall_file_is_the_packaged_format_and_loads_as_the_wall(tmp_path):
    names, positions = world_markers()
    cal = calibrate(names, positions, CalibrationConfig(plane_markers=WAND,
                                                        marker_height=HEIGHT))
    path = tmp_path / 'wall.yaml'
    path.write_text(format_wall_file(cal, "capture 'a'.csv"))
    # a complete wall file: it replaces the packaged one, and overlays it
    robot = load_robot(wall_file=path)
    assert robot.wall == cal.wall == load_wall(path)
    assert 'calibrate_wall' in robot.source('wall.origin')
    assert "capture 'a'.csv: 6 markers" in robot.source('wall.yaw')
    packaged = yaml.safe_load((pathlib.Path(__file__).parents[2] / 'trident_description'
                               / 'config' / 'wall.yaml').read_text())
    written = yaml.safe_load(path.read_text())
    assert set(written) == set(packaged) and set(written['wall']) == set(packaged['wall'])


def _write_capture(path: pathlib.Path, names: list[str], positions: np.ndarray) -> None:
    """A Nexus export as the lab's: mm, a subject prefix, a robot's head markers too."""
    head = np.full((len(positions), 4, 3), np.nan)
    head[:, :, :] = [[0.6, 1.9, 0.5], [0.62, 1.9, 0.5], [0.61, 1.91, 0.5], [0.61, 1.89, 0.5]]
    traj = NexusTrajectories(rate=100.0, frames=np.arange(1, len(positions) + 1),
                             sub_frames=np.zeros(len(positions), dtype=int),
                             markers=[*names, 'head1', 'head2', 'head3', 'head4'],
                             positions=1e3 * np.concatenate([positions, head], axis=1),
                             units='mm', subject='Wall')
    write_nexus(path, traj, sep=';', newline='\r\n')


def test_a_nexus_capture_through_the_cli_gives_the_wall_mocap_then_uses(tmp_path, capsys):
    names, positions = world_markers()
    capture = tmp_path / 'wall_markers.csv'
    _write_capture(capture, names, positions)
    out = tmp_path / 'lab' / 'wall.yaml'
    code = main(['--nexus', str(capture), '--out', str(out), '--plane-markers', *WAND,
                 '--marker-height', str(HEIGHT)])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    shown = re.search(r'tilt (\S+) deg from vertical, yaw (\S+) deg', printed.out)
    assert float(shown[1]) == pytest.approx(17.3, abs=0.1)
    assert float(shown[2]) == pytest.approx(4.2, abs=0.1)
    assert 'plane residual' in printed.out and f'wrote {out}' in printed.out
    wall = load_wall(out)
    assert np.linalg.norm(np.array(wall.origin) - ORIGIN) < 5e-4
    assert rotation_error(wall_rotation(wall.tilt, wall.yaw), true_rotation()) < \
        math.radians(0.1)
    # the head markers of that capture, mapped with the written wall: where they are on it
    head_world = np.array([[0.1, 0.5, 0.015], [0.1, 0.46, 0.015], [0.12, 0.48, 0.015],
                           [0.08, 0.48, 0.015]]) @ true_rotation().T + ORIGIN
    xy, heading = head_from_markers(head_world[None], ['head1', 'head2', 'head3', 'head4'],
                                    MarkerConfig(alpha=wall.tilt, yaw=wall.yaw,
                                                 origin=wall.origin))
    np.testing.assert_allclose(xy[0], [0.1, 0.48], atol=5e-4)
    assert heading[0] == pytest.approx(math.pi / 2, abs=math.radians(0.1))


def test_the_cli_refuses_bad_markers_and_writes_nothing(tmp_path, capsys):
    names, positions = world_markers(lift={'wand2': 0.02})
    capture = tmp_path / 'bent.csv'
    _write_capture(capture, names, positions)
    out = tmp_path / 'wall.yaml'
    code = main(['--nexus', str(capture), '--out', str(out), '--plane-markers', *WAND])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert err.startswith("calibrate_wall: error: markers not coplanar: 'wand2' is +")
    code = main(['--nexus', str(tmp_path / 'absent.csv'), '--out', str(out)])
    assert code == 2 and 'calibrate_wall: error:' in capsys.readouterr().err
    assert not out.exists()


def test_the_live_marker_topic_through_the_installed_cli(processes, make_node, tmp_path):
    """calibrate_wall as `ros2 run` starts it, fed MarkerSet frames over DDS like the bridge."""
    import threading

    from geometry_msgs.msg import Point

    from trident_common import names as topics
    from trident_common_ros import qos
    from trident_msgs.msg import MarkerSet

    labels, positions = world_markers(frames=1000)
    out = tmp_path / 'wall.yaml'
    proc = processes.start('trident_mocap', 'calibrate_wall', '--out', str(out), '--duration',
                           '1.0', '--timeout', '30', '--plane-markers', *WAND,
                           '--marker-height', str(HEIGHT))
    pub = make_node('fake_vicon').create_publisher(MarkerSet, topics.MOCAP_MARKERS,
                                                   qos.MEASUREMENT)
    done = threading.Event()

    def publish() -> None:  # 100 Hz, as Vicon; an occluded marker as (0, 0, 0), as some do
        for i in range(len(positions)):
            msg = MarkerSet(frame_number=i, names=labels)
            msg.header.frame_id = 'world'
            msg.positions = [Point() if not np.isfinite(p).all() else
                             Point(x=p[0], y=p[1], z=p[2]) for p in positions[i]]
            msg.occluded = [False] * len(labels)
            pub.publish(msg)
            if done.wait(0.01):
                return
    thread = threading.Thread(target=publish)
    thread.start()
    try:
        assert proc.wait(60) == 0, processes.output(proc)
    finally:
        done.set()
        thread.join()
    wall = load_wall(out)
    assert np.linalg.norm(np.array(wall.origin) - ORIGIN) < 5e-4
    assert rotation_error(wall_rotation(wall.tilt, wall.yaw), true_rotation()) < \
        math.radians(0.1)
    assert 'frames of /trident/mocap/markers' in load_robot(wall_file=out).source('wall.tilt')


def test_no_live_markers_is_a_clear_error(processes, tmp_path):
    out = tmp_path / 'wall.yaml'
    proc = processes.start('trident_mocap', 'calibrate_wall', '--out', str(out), '--timeout',
                           '1')
    assert proc.wait(60) == 2
    assert 'calibrate_wall: error: no MarkerSet on /trident/mocap/markers in 1 s' in \
        processes.output(proc)
    assert not out.exists()
