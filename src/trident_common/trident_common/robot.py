"""The robot file: every constant of Trident Climber once, with its unit and source (pure).

The constants live in ``trident_description/config/robot.yaml`` (the robot) and ``wall.yaml``
(the wall and gravity). Each leaf is a mapping ``{value: ..., unit: ..., source: ...}``; the
source names the datasheet, measurement or paper the value comes from and must not be empty.

Overlays (a calibration, a what-if study) are partial YAML files or mappings in the same tree.
They are merged onto the defaults in order; an overlay leaf may be a full mapping or a bare value
(its source then names the overlay). Unknown keys, wrong units and non-physical values are
refused with a :class:`RobotFileError` that names the field and the file it came from.

No rclpy, no messages: the sim, mocap, the driver's defaults, the pulse limits, the URDF and the
firmware header generator all read the robot through :func:`load_robot` / :func:`default_robot`.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
import functools
import math
import os
import pathlib
from typing import Any, Union

import yaml

PACKAGE = 'trident_description'
ROBOT_FILE = 'robot.yaml'
WALL_FILE = 'wall.yaml'

Overlay = Union[str, os.PathLike, Mapping[str, Any]]
STOP_MODELS = ('spring_damper', 'none')  # joint stop models (docs/joint_stops_and_slip.md)


class RobotFileError(ValueError):
    """The robot file or an overlay is unusable; the message names the field and the file."""


def _positive(v: float) -> str | None:
    return None if v > 0.0 else 'must be > 0'


def _non_negative(v: float) -> str | None:
    return None if v >= 0.0 else 'must be >= 0'


def _fraction(v: float) -> str | None:
    return None if 0.0 <= v <= 1.0 else 'must be in [0, 1]'


def _joint_limit(v: float) -> str | None:
    return None if 0.0 < v <= math.pi else 'must be in (0, pi] rad'


def _tilt(v: float) -> str | None:
    return None if 0.0 <= v < math.pi / 2 else 'must be in [0, pi/2) rad'


def _stop_model(v: str) -> str | None:
    return None if v in STOP_MODELS else f'must be one of {", ".join(STOP_MODELS)}'


def _yaw(v: float) -> str | None:
    return None if -math.pi <= v <= math.pi else 'must be in [-pi, pi] rad'


def _point(v: tuple[float, ...]) -> str | None:
    return None if len(v) == 3 else 'needs 3 numbers (x, y, z)'


# dotted path -> (unit, kind, check); '*' stands for a motor preset name. Declared once here.
_NUMBER, _TEXT, _VECTOR = 'number', 'text', 'vector'
_Check = Callable[[Any], Union[str, None]]
SCHEMA: dict[str, tuple[str, str, _Check | None]] = {
    'link.length': ('m', _NUMBER, _positive),
    'link.mass': ('kg', _NUMBER, _positive),
    'link.com': ('-', _NUMBER, _fraction),
    'link.inertia_scale': ('-', _NUMBER, _positive),
    'joint.limit': ('rad', _NUMBER, _joint_limit),
    'joint.trip_margin': ('rad', _NUMBER, _non_negative),
    'joint.stop.model': ('-', _TEXT, _stop_model),
    'joint.stop.stiffness': ('N*m/rad', _NUMBER, _non_negative),
    'joint.stop.damping': ('N*m*s/rad', _NUMBER, _non_negative),
    'markers.along': ('m', _NUMBER, _positive),
    'markers.across': ('m', _NUMBER, _positive),
    'markers.height': ('m', _NUMBER, _non_negative),
    'drag.lateral': ('N', _NUMBER, _non_negative),
    'drag.vertical': ('N', _NUMBER, _non_negative),
    'drag.velocity_epsilon': ('m/s', _NUMBER, _positive),
    'contact.slip': ('m', _NUMBER, _non_negative),
    'contact.slip_min_rise': ('m', _NUMBER, _non_negative),
    'supply.voltage': ('V', _NUMBER, _positive),
    'supply.low_voltage': ('V', _NUMBER, _positive),
    'supply.cutoff_voltage': ('V', _NUMBER, _positive),
    'supply.full_voltage': ('V', _NUMBER, _positive),
    'encoder.counts_per_motor_rev': ('counts/rev', _NUMBER, _positive),
    'motor.installed': ('-', _TEXT, None),
    'motor.spec_voltage': ('V', _NUMBER, _positive),
    'motor.presets.*.gear_ratio': ('-', _NUMBER, _positive),
    'motor.presets.*.no_load_speed': ('rad/s', _NUMBER, _positive),
    'motor.presets.*.stall_torque': ('N*m', _NUMBER, _positive),
    'motor.presets.*.stall_current': ('A', _NUMBER, _positive),
    'control.kp': ('N*m/rad', _NUMBER, _non_negative),
    'control.kd': ('N*m*s/rad', _NUMBER, _non_negative),
    'control.watchdog_timeout': ('s', _NUMBER, _positive),
    'wall.tilt': ('rad', _NUMBER, _tilt),
    'wall.yaw': ('rad', _NUMBER, _yaw),
    'wall.origin': ('m', _VECTOR, _point),
    'gravity': ('m/s^2', _NUMBER, _positive),
}
_PRESET_FIELDS = tuple(k.rsplit('.', 1)[1] for k in SCHEMA if k.startswith('motor.presets.*.'))


@dataclass(frozen=True)
class Link:
    """One of the three identical links."""

    length: float  # [m] L
    mass: float  # [kg] m
    com: float  # [-] CoM position as a fraction of the length from the proximal end
    inertia_scale: float  # [-] k_isf, the gearbox's reflected inertia

    @property
    def inertia(self) -> float:
        """Moment of inertia about the CoM, ``k_isf*m*L^2/12`` [kg*m^2]."""
        return self.inertia_scale * self.mass * self.length ** 2 / 12.0


@dataclass(frozen=True)
class MarkerLayout:
    """The four Vicon head markers on link 1, offsets from the head point P1."""

    along: float  # [m] head1 / head2 at +-along on link 1's axis
    across: float  # [m] head3 / head4 at +-across, perpendicular in the wall plane
    height: float  # [m] all four out of the wall

    def offsets(self) -> tuple[tuple[float, float, float], ...]:
        """Return head1..head4 in the head frame (x along link 1, z out of the wall) [m]."""
        a, c, h = self.along, self.across, self.height
        return ((a, 0.0, h), (-a, 0.0, h), (0.0, c, h), (0.0, -c, h))


@dataclass(frozen=True)
class Drag:
    """Coulomb drag of the wall on each link."""

    lateral: float  # [N] C_x
    vertical: float  # [N] C_y
    velocity_epsilon: float  # [m/s] sgn(v) ~ tanh(v / velocity_epsilon)


@dataclass(frozen=True)
class MotorPreset:
    """One gearmotor at its spec voltage; speeds and torques on the joint (gearbox output)."""

    name: str
    gear_ratio: float  # [-] exact gearbox ratio
    no_load_speed: float  # [rad/s] omega_NL
    stall_torque: float  # [N*m] tau_ST
    stall_current: float  # [A]

    @property
    def torque_constant(self) -> float:
        """Joint-side torque constant ``k_T = tau_ST / i_stall`` [N*m/A]."""
        return self.stall_torque / self.stall_current


@dataclass(frozen=True)
class Wall:
    """The climbing wall in the motion-capture world."""

    tilt: float  # [rad] alpha, from vertical
    origin: tuple[float, float, float]  # [m] wall-frame origin in the mocap world frame
    yaw: float = 0.0  # [rad] wall +x from world +x, about world z


@dataclass(frozen=True)
class Robot:
    """Trident Climber's constants, SI units; ``sources`` maps each dotted field to its source."""

    link: Link
    joint_limit: float  # [rad] +- range of each joint
    joint_trip_margin: float  # [rad] firmware: motors off beyond joint_limit + this
    joint_stop: str  # stop model at the limits: 'spring_damper' or 'none'
    stop_stiffness: float  # [N*m/rad]
    stop_damping: float  # [N*m*s/rad]
    markers: MarkerLayout
    drag: Drag
    slip: float  # [m] slip down the wall at re-attachment
    slip_min_rise: float  # [m] a flight rising less keeps the spines engaged (no slip)
    supply_voltage: float  # [V]
    supply_low_voltage: float  # [V] battery to be charged below this (at rest)
    supply_cutoff_voltage: float  # [V] the firmware trips UNDERVOLTAGE below this
    supply_full_voltage: float  # [V] a fully charged battery (at rest)
    counts_per_motor_rev: float  # [counts/rev] encoder on the motor shaft
    motor: str  # installed preset name
    spec_voltage: float  # [V] where the presets' speeds and torques hold
    presets: tuple[MotorPreset, ...]
    kp: float  # [N*m/rad]
    kd: float  # [N*m*s/rad]
    watchdog_timeout: float  # [s] firmware: motors off without a host packet this long
    wall: Wall
    gravity: float  # [m/s^2]
    sources: Mapping[str, str]
    files: tuple[str, ...]  # what was read, defaults first, then the overlays

    def preset(self, name: str | None = None) -> MotorPreset:
        """Return the preset ``name`` (default: the installed motor).

        :raises RobotFileError: for an unknown preset name.
        """
        name = self.motor if name is None else name
        for p in self.presets:
            if p.name == name:
                return p
        raise RobotFileError(f'motor {name!r} unknown: choose one of '
                             f'{", ".join(self.motor_names)}')

    @property
    def motor_names(self) -> tuple[str, ...]:
        """Names of the motor presets, as in the file."""
        return tuple(p.name for p in self.presets)

    @property
    def torque_constant(self) -> float:
        """Joint-side k_T of the installed motor [N*m/A]."""
        return self.preset().torque_constant

    @property
    def counts_per_joint_rev(self) -> float:
        """Encoder counts per joint revolution of the installed motor (12 x 75.81 = 909.72)."""
        return self.counts_per_motor_rev * self.preset().gear_ratio

    @property
    def max_joint_speed(self) -> float:
        """No-load joint speed of the installed motor at the supply voltage [rad/s]."""
        return self.preset().no_load_speed * self.supply_voltage / self.spec_voltage

    @property
    def total_mass(self) -> float:
        """Mass of the three links [kg]."""
        return 3.0 * self.link.mass

    def source(self, field: str) -> str:
        """Return the source of the dotted ``field`` (e.g. ``'link.mass'``)."""
        try:
            return self.sources[field]
        except KeyError:
            raise RobotFileError(f'no field {field!r} in the robot file') from None


def _share_dir() -> pathlib.Path:
    try:
        from ament_index_python.packages import (  # noqa: I100 (optional at run time)
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return _source_dir()
    try:
        return pathlib.Path(get_package_share_directory(PACKAGE)) / 'config'
    except (PackageNotFoundError, ValueError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        return _source_dir()


def _source_dir() -> pathlib.Path:
    return pathlib.Path(__file__).resolve().parents[2] / PACKAGE / 'config'


def robot_file_path() -> pathlib.Path:
    """Return the installed ``robot.yaml`` (ament index), else the source tree's."""
    return _share_dir() / ROBOT_FILE


def wall_file_path() -> pathlib.Path:
    """Return the installed ``wall.yaml`` (ament index), else the source tree's."""
    return _share_dir() / WALL_FILE


def _read(path: pathlib.Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise RobotFileError(f'cannot read robot file {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise RobotFileError(f'robot file {path} is not valid YAML: {exc}') from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise RobotFileError(f'robot file {path}: expected a mapping at the top level')
    return data


def _schema_key(path: str) -> str | None:
    parts = path.split('.')
    if len(parts) == 4 and parts[:2] == ['motor', 'presets']:
        parts[2] = '*'
    key = '.'.join(parts)
    return key if key in SCHEMA else None


def _is_leaf(node: object) -> bool:
    return not isinstance(node, Mapping) or 'value' in node


def _flatten(tree: Mapping[str, Any], where: str, prefix: str = '') -> dict[str, dict]:
    """Return ``{dotted path: leaf mapping}``; a bare value becomes ``{value: v}``."""
    out: dict[str, dict] = {}
    for key, node in tree.items():
        path = f'{prefix}{key}'
        if _is_leaf(node):
            out[path] = dict(node) if isinstance(node, Mapping) else {'value': node}
            continue
        if not node:
            raise RobotFileError(f'{path}: empty mapping ({where})')
        out.update(_flatten(node, where, f'{path}.'))
    return out


def _number(path: str, value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RobotFileError(f'{path} = {value!r}: must be a number ({where})')
    if not math.isfinite(value):
        raise RobotFileError(f'{path} = {value!r}: must be a finite number ({where})')
    return float(value)


def _check_leaf(path: str, leaf: dict, where: str) -> object:
    """Return the leaf's validated value (float, str or 3-tuple)."""
    key = _schema_key(path)
    if key is None:
        raise RobotFileError(f'unknown field {path!r} ({where})')
    unit, kind, check = SCHEMA[key]
    extra = set(leaf) - {'value', 'unit', 'source'}
    if extra:
        raise RobotFileError(f'{path}: unknown keys {sorted(extra)}; a leaf has value, unit '
                             f'and source ({where})')
    if leaf.get('unit', unit) != unit:
        raise RobotFileError(f'{path}: unit {leaf["unit"]!r}, expected {unit!r} ({where})')
    source = leaf.get('source')
    if not isinstance(source, str) or not source.strip():
        raise RobotFileError(f'{path}: no source (datasheet, measurement or paper) ({where})')
    raw = leaf['value']
    if kind == _TEXT:
        if not isinstance(raw, str) or not raw:
            raise RobotFileError(f'{path} = {raw!r}: must be a non-empty string ({where})')
        value: object = raw
    elif kind == _VECTOR:
        if not isinstance(raw, (list, tuple)):
            raise RobotFileError(f'{path} = {raw!r}: must be a list of numbers ({where})')
        value = tuple(_number(path, x, where) for x in raw)
    else:
        value = _number(path, raw, where)
    problem = check(value) if check is not None else None
    if problem:
        raise RobotFileError(f'{path} = {raw!r} {unit}: {problem} ({where})')
    return value


def _merge(leaves: dict[str, dict], origins: dict[str, str], layer: Mapping[str, Any],
           where: str) -> None:
    for path, leaf in _flatten(layer, where).items():
        if path in leaves:
            merged = {**leaves[path], **leaf}
            if 'source' not in leaf:
                merged['source'] = f'overlay {where}'
        else:
            merged = leaf
        leaves[path] = merged
        origins[path] = where


def _layer(overlay: Overlay) -> tuple[Mapping[str, Any], str]:
    if isinstance(overlay, Mapping):
        return overlay, 'overlay mapping'
    path = pathlib.Path(overlay)
    return _read(path), str(path)


def load_robot(overlays: Iterable[Overlay] = (), robot_file: Overlay | None = None,
               wall_file: Overlay | None = None) -> Robot:
    """Read the robot and wall files, merge ``overlays`` onto them in order, validate.

    :param overlays: partial robot files (paths or mappings), applied in order.
    :param robot_file: replaces the packaged ``robot.yaml`` (path or mapping).
    :param wall_file: replaces the packaged ``wall.yaml`` (path or mapping).
    :raises RobotFileError: naming the field and file for a missing, unknown, mis-unit,
        unsourced or non-physical value, and for an unreadable file.
    """
    leaves: dict[str, dict] = {}
    origins: dict[str, str] = {}
    files: list[str] = []
    for layer in (robot_file if robot_file is not None else robot_file_path(),
                  wall_file if wall_file is not None else wall_file_path(), *overlays):
        tree, where = _layer(layer)
        _merge(leaves, origins, tree, where)
        files.append(where)
    values = {path: _check_leaf(path, leaf, origins[path]) for path, leaf in leaves.items()}
    defaults = ', '.join(files[:2])
    for key in SCHEMA:
        if '*' not in key and key not in values:
            raise RobotFileError(f'{key}: missing ({defaults})')
    names = sorted({p.split('.')[2] for p in values if p.startswith('motor.presets.')})
    if not names:
        raise RobotFileError(f'motor.presets: no motor preset ({defaults})')
    presets = []
    for name in names:
        got = {}
        for field in _PRESET_FIELDS:
            path = f'motor.presets.{name}.{field}'
            if path not in values:
                raise RobotFileError(f'{path}: missing ({defaults})')
            got[field] = values[path]
        presets.append(MotorPreset(name=name, **got))
    presets.sort(key=lambda p: p.gear_ratio)
    robot = Robot(
        link=Link(values['link.length'], values['link.mass'], values['link.com'],
                  values['link.inertia_scale']),
        joint_limit=values['joint.limit'],
        joint_trip_margin=values['joint.trip_margin'],
        joint_stop=values['joint.stop.model'],
        stop_stiffness=values['joint.stop.stiffness'],
        stop_damping=values['joint.stop.damping'],
        markers=MarkerLayout(values['markers.along'], values['markers.across'],
                             values['markers.height']),
        drag=Drag(values['drag.lateral'], values['drag.vertical'],
                  values['drag.velocity_epsilon']),
        slip=values['contact.slip'],
        slip_min_rise=values['contact.slip_min_rise'],
        supply_voltage=values['supply.voltage'],
        supply_low_voltage=values['supply.low_voltage'],
        supply_cutoff_voltage=values['supply.cutoff_voltage'],
        supply_full_voltage=values['supply.full_voltage'],
        counts_per_motor_rev=values['encoder.counts_per_motor_rev'],
        motor=values['motor.installed'],
        spec_voltage=values['motor.spec_voltage'],
        presets=tuple(presets),
        kp=values['control.kp'],
        kd=values['control.kd'],
        watchdog_timeout=values['control.watchdog_timeout'],
        wall=Wall(values['wall.tilt'], values['wall.origin'], values['wall.yaw']),
        gravity=values['gravity'],
        sources={path: leaf['source'] for path, leaf in sorted(leaves.items())},
        files=tuple(files),
    )
    if robot.motor not in robot.motor_names:
        raise RobotFileError(f'motor.installed = {robot.motor!r}: not one of the presets '
                             f'{", ".join(robot.motor_names)} ({origins["motor.installed"]})')
    return robot


def load_wall(path: Overlay) -> Wall:
    """Return the wall of a wall file (wall.yaml's format, complete or only its ``wall:`` part).

    The file is read as an overlay onto the packaged files, so a calibration that writes only
    the wall is enough.

    :raises RobotFileError: naming the field and file, as :func:`load_robot`.
    """
    return load_robot([path]).wall


@functools.lru_cache(maxsize=1)
def default_robot() -> Robot:
    """Return the packaged robot without overlays (read once per process)."""
    return load_robot()
