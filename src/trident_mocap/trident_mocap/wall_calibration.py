"""Wall calibration: the wall frame in the mocap world from markers on the wall (pure numpy).

Three or more markers stuck on the wall surface (an origin, one along +x, one along +y, any
number of further points, e.g. a wand's) are averaged over a capture, a plane is fitted to them,
and the wall frame of docs/frames.md#wall-in-world follows from its normal: the tilt from
vertical and the yaw about world z (wall +x is horizontal and wall +y the line of steepest
ascent by definition, because the model's gravity acts along -y), the origin the origin marker
brought down onto the wall surface. The x and y markers only fix the orientation (wall +z = x
cross y, out of the wall) and are checked against the axes they should lie on.

Refused, with a :class:`WallCalibrationError` that names the marker and the bound: a missing or
rarely seen marker, one that moved during the capture, markers closer together than
``min_separation``, three on one line, markers off a common plane, and a frame the model cannot
use (a wall leaning toward the observer, a floor). docs/frames.md#calibrating-the-wall.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import datetime
import math

import numpy as np

from trident_common.frames import wall_rotation
from trident_common.robot import Robot, Wall, default_robot

DEFAULT_ORIGIN = 'wall_origin'  # marker labels in the lab's Vicon subject (docs/frames.md)
DEFAULT_X = 'wall_x'
DEFAULT_Y = 'wall_y'
MIN_AXES_ANGLE = math.radians(30.0)  # x-origin-y: below this (or above 180 - it), one line
MAX_TILT = math.radians(85.0)  # a wall nearly horizontal has no defined yaw


class WallCalibrationError(ValueError):
    """The markers cannot give a wall frame; the message names the marker and the bound."""


@dataclass(frozen=True)
class CalibrationConfig:
    """Which markers define the wall, and the bounds they must meet."""

    origin_marker: str = DEFAULT_ORIGIN
    x_marker: str = DEFAULT_X  # to the right of the origin, level with it
    y_marker: str = DEFAULT_Y  # above the origin, up the wall
    plane_markers: tuple[str, ...] = ()  # further points on the wall (a wand's), plane only
    marker_height: float = 0.0  # [m] marker centres above the wall surface
    min_separation: float = 0.1  # [m] between any two of the markers
    max_residual: float = 0.002  # [m] largest distance of a marker from the fitted plane
    max_axis_angle: float = math.radians(10.0)  # [rad] x / y marker off wall +x / +y
    max_jitter: float = 0.002  # [m] RMS scatter of a marker over the capture (it moved)
    min_samples: int = 10  # frames each marker must be seen in

    def __post_init__(self) -> None:
        names = self.names
        if len(set(names)) != len(names):
            raise WallCalibrationError(f'markers {list(names)}: each may be named only once')
        for field in ('min_separation', 'max_residual', 'max_axis_angle', 'max_jitter'):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0.0):
                raise WallCalibrationError(f'{field} = {value!r}: must be finite and > 0')
        if not (math.isfinite(self.marker_height) and self.marker_height >= 0.0):
            raise WallCalibrationError(f'marker_height = {self.marker_height!r} m: must be '
                                       'finite and >= 0')
        if self.min_samples < 1:
            raise WallCalibrationError(f'min_samples = {self.min_samples}: must be >= 1')

    @property
    def names(self) -> tuple[str, ...]:
        """Return the markers used: origin, x, y, then the plane markers."""
        return (self.origin_marker, self.x_marker, self.y_marker, *self.plane_markers)


@dataclass(frozen=True)
class WallCalibration:
    """The measured wall and how well the markers fit it."""

    wall: Wall  # tilt [rad], origin [m, world], yaw [rad]
    names: tuple[str, ...]  # origin, x, y, plane markers
    points: np.ndarray  # (M, 3) [m] mean marker positions in world
    samples: np.ndarray  # (M,) frames each marker was seen in
    jitter: np.ndarray  # (M,) [m] RMS scatter of each marker over the capture
    residuals: np.ndarray  # (M,) [m] signed distance from the fitted plane (+ out of the wall)
    x_angle: float  # [rad] the x marker seen from the origin, from wall +x toward +y
    y_angle: float  # [rad] the y marker seen from the origin, from wall +y toward -x

    @property
    def rms_residual(self) -> float:
        """Return the RMS distance of the markers from the plane [m]."""
        return float(np.sqrt(np.mean(self.residuals ** 2)))

    @property
    def rotation(self) -> np.ndarray:
        """Return R, the wall axes in world coordinates (columns)."""
        return wall_rotation(self.wall.tilt, self.wall.yaw)

    def in_wall(self) -> np.ndarray:
        """Return the marker positions (M, 3) in the calibrated wall frame [m]."""
        return (self.points - np.asarray(self.wall.origin)) @ self.rotation


def marker_statistics(names: Sequence[str], positions: np.ndarray, config: CalibrationConfig
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the mean position, RMS scatter and sample count of each configured marker.

    :param names: the capture's marker labels (M_all,).
    :param positions: (N, M_all, 3) [m] in world, NaN where occluded.
    :return: points (M, 3) [m], jitter (M,) [m], samples (M,), in ``config.names`` order.
    :raises WallCalibrationError: for a marker missing, seen too rarely or moving.
    """
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[1:] != (len(names), 3):
        raise WallCalibrationError(f'positions shape {p.shape} does not match {len(names)} '
                                   'markers x 3')
    index = {name: i for i, name in enumerate(names)}
    missing = [n for n in config.names if n not in index]
    if missing:
        raise WallCalibrationError(f'marker {missing[0]!r} not in the capture (it has '
                                   f'{", ".join(names) or "no markers"}): name the wall markers '
                                   'with --origin-marker, --x-marker, --y-marker')
    points, jitter, counts = [], [], []
    for name in config.names:
        track = p[:, index[name]]
        seen = track[np.isfinite(track).all(axis=1)]
        if len(seen) < config.min_samples:
            raise WallCalibrationError(f'marker {name!r} seen in {len(seen)} of {len(p)} '
                                       f'frames (needs {config.min_samples}): is it in view?')
        mean = seen.mean(axis=0)
        scatter = float(np.sqrt(np.mean(np.sum((seen - mean) ** 2, axis=1))))
        if scatter > config.max_jitter:
            raise WallCalibrationError(f'marker {name!r} scatters {1e3 * scatter:.1f} mm RMS '
                                       f'over the capture (max {1e3 * config.max_jitter:g} mm): '
                                       'it moved, or its label swapped with another marker')
        points.append(mean)
        jitter.append(scatter)
        counts.append(len(seen))
    return np.array(points), np.array(jitter), np.array(counts)


def fit_wall(names: Sequence[str], points: np.ndarray, config: CalibrationConfig
             ) -> tuple[Wall, np.ndarray, float, float]:
    """Fit the wall frame to mean marker positions (origin, x, y first).

    :param names: labels of ``points``, for the messages.
    :param points: (M, 3) [m] in world, M >= 3.
    :return: the wall, signed plane residuals (M,) [m], x and y marker angles [rad].
    :raises WallCalibrationError: for markers too close, on one line, off a plane, or a frame
        the model cannot use.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3 or len(pts) != len(names):
        raise WallCalibrationError(f'need 3 or more markers (origin, x, y), got {len(pts)}')
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            gap = float(np.linalg.norm(pts[i] - pts[j]))
            if gap < config.min_separation:
                raise WallCalibrationError(
                    f'markers {names[i]!r} and {names[j]!r} are {1e3 * gap:.1f} mm apart '
                    f'(min {1e3 * config.min_separation:g} mm): too close together to give '
                    'the wall its direction; spread them out')
    origin, ex, ey = pts[0], pts[1] - pts[0], pts[2] - pts[0]
    cross = np.cross(ex, ey)
    angle = math.atan2(float(np.linalg.norm(cross)), float(ex @ ey))
    if not MIN_AXES_ANGLE <= angle <= math.pi - MIN_AXES_ANGLE:
        raise WallCalibrationError(
            f'markers {names[0]!r}, {names[1]!r}, {names[2]!r} are nearly on one line (angle '
            f'{math.degrees(angle):.1f} deg at the origin, needs '
            f'{math.degrees(MIN_AXES_ANGLE):g}..{180 - math.degrees(MIN_AXES_ANGLE):g} deg): '
            'they define no plane')
    centroid = pts.mean(axis=0)
    normal = np.linalg.svd(pts - centroid)[2][2]
    if normal @ cross < 0.0:  # wall +z = x cross y: out of the wall, toward the observer
        normal = -normal
    residuals = (pts - centroid) @ normal
    worst = int(np.argmax(np.abs(residuals)))
    if abs(residuals[worst]) > config.max_residual:
        raise WallCalibrationError(
            f'markers not coplanar: {names[worst]!r} is {1e3 * residuals[worst]:+.1f} mm off '
            f'the plane of the others (max {1e3 * config.max_residual:g} mm); is every marker '
            'on the wall surface?')
    tilt = math.asin(max(-1.0, min(1.0, float(normal[2]))))
    if tilt < 0.0:
        raise WallCalibrationError(
            f'the wall leans toward the observer (tilt {math.degrees(tilt):.1f} deg from '
            f'vertical; the model needs 0..{math.degrees(MAX_TILT):g} deg): or {names[1]!r} '
            f'is left of {names[0]!r}, or {names[2]!r} below it')
    if tilt > MAX_TILT:
        raise WallCalibrationError(
            f'the markers lie {90 - math.degrees(tilt):.1f} deg from horizontal (tilt '
            f'{math.degrees(tilt):.1f} deg, max {math.degrees(MAX_TILT):g}): a floor, not a '
            'wall; its yaw is undefined')
    x_axis = np.cross([0.0, 0.0, 1.0], normal)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(normal, x_axis)
    yaw = math.atan2(float(x_axis[1]), float(x_axis[0]))
    x_angle = math.atan2(float(ex @ y_axis), float(ex @ x_axis))
    y_angle = math.atan2(-float(ey @ x_axis), float(ey @ y_axis))
    for name, value, axis in ((names[1], x_angle, '+x (level, to the right)'),
                              (names[2], y_angle, '+y (straight up the wall)')):
        if abs(value) > config.max_axis_angle:
            raise WallCalibrationError(
                f'marker {name!r} is {math.degrees(value):+.1f} deg off wall {axis} as seen '
                f'from {names[0]!r} (max {math.degrees(config.max_axis_angle):g} deg): place '
                'it along the axis, or check the labels')
    surface = origin - (float((origin - centroid) @ normal) + config.marker_height) * normal
    wall = Wall(tilt=tilt, origin=tuple(float(v) for v in surface), yaw=yaw)
    return wall, residuals, x_angle, y_angle


def calibrate(names: Sequence[str], positions: np.ndarray,
              config: CalibrationConfig | None = None) -> WallCalibration:
    """Return the wall frame from a capture of the wall markers.

    :param names: the capture's marker labels.
    :param positions: (N, M, 3) [m] world positions over N frames, NaN where occluded.
    :raises WallCalibrationError: naming the marker and the bound it misses.
    """
    config = CalibrationConfig() if config is None else config
    points, jitter, samples = marker_statistics(names, positions, config)
    wall, residuals, x_angle, y_angle = fit_wall(config.names, points, config)
    return WallCalibration(wall, config.names, points, samples, jitter, residuals, x_angle,
                           y_angle)


def format_report(cal: WallCalibration) -> str:
    """Return a human-readable report: the wall, then one line per marker (mm, deg)."""
    w = cal.wall
    lines = [f'wall: tilt {math.degrees(w.tilt):.3f} deg from vertical, yaw '
             f'{math.degrees(w.yaw):+.3f} deg, origin ({", ".join(f"{v:.4f}" for v in w.origin)})'
             ' m in world',
             f'plane residual {1e3 * cal.rms_residual:.2f} mm RMS over {len(cal.names)} '
             f'markers; x marker {math.degrees(cal.x_angle):+.2f} deg from level, y marker '
             f'{math.degrees(cal.y_angle):+.2f} deg from the steepest ascent',
             f'{"marker":<16}{"frames":>8}{"wall x mm":>11}{"wall y mm":>11}'
             f'{"plane mm":>10}{"jitter mm":>11}']
    for name, n, p, r, j in zip(cal.names, cal.samples, cal.in_wall(), cal.residuals,
                                cal.jitter, strict=True):
        lines.append(f'{name:<16}{n:>8d}{1e3 * p[0]:>11.1f}{1e3 * p[1]:>11.1f}'
                     f'{1e3 * r:>+10.2f}{1e3 * j:>11.2f}')
    return '\n'.join(lines) + '\n'


def _quoted(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def format_wall_file(cal: WallCalibration, source: str, robot: Robot | None = None,
                     when: datetime.datetime | None = None) -> str:
    """Return the calibration as a wall file, in the packaged wall.yaml's format.

    It is a complete wall file (gravity copied from ``robot``), so it can replace the packaged
    one, or be given to mocap_node's ``wall_file`` and analyze's ``--wall``.

    :param source: what was measured (a capture file's name, a topic), for the sources.
    """
    robot = default_robot() if robot is None else robot
    when = datetime.datetime.now(datetime.UTC) if when is None else when
    stamp = when.strftime('%Y-%m-%d %H:%M UTC')
    fit = (f'calibrate_wall {stamp} from {source}: {len(cal.names)} markers, plane residual '
           f'{1e3 * cal.rms_residual:.2f} mm RMS')
    w = cal.wall
    origin = ', '.join(repr(v) for v in w.origin)
    return '\n'.join([
        '# The climbing wall in the motion-capture world, measured by calibrate_wall',
        "# (docs/frames.md#calibrating-the-wall). The format of trident_description's wall.yaml:",
        '# give it to mocap_node (wall_file:=FILE) and analyze (--wall FILE), or copy it over',
        "# the packaged wall.yaml to make it every node's default.",
        '',
        'wall:',
        f'  tilt:                     # from vertical, {math.degrees(w.tilt):.3f} deg',
        f'    {{value: {w.tilt!r}, unit: rad, source: {_quoted(fit)}}}',
        f'  yaw:                      # wall +x from world +x about world z, '
        f'{math.degrees(w.yaw):.3f} deg',
        f'    {{value: {w.yaw!r}, unit: rad, source: {_quoted(fit)}}}',
        '  origin:                   # wall-frame origin in the mocap world frame (x, y, z)',
        f'    {{value: [{origin}], unit: m, source: {_quoted(fit)}}}',
        '',
        'gravity:',
        f'  {{value: {robot.gravity!r}, unit: m/s^2, '
        f'source: {_quoted(robot.source("gravity"))}}}',
        '',
    ])
