"""Robot parameters of Trident Climber (SI units), motor presets and the YAML loader."""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
import math
import pathlib
from typing import Any

import yaml

from trident_common.frames import WALL_TILT
from trident_common.pulse import JOINT_LIMIT, MOTOR_SPEC_VOLTAGE, NO_LOAD_SPEED_6V, SUPPLY_VOLTAGE

CONFIG_NAME = 'robot.yaml'
_RPM = 2.0 * math.pi / 60.0  # [rad/s per RPM]
JOINT_STOP_MODELS = ('spring_damper', 'none')


class ParamError(ValueError):
    """A robot or pulse parameter is non-physical; the message names the parameter."""


@dataclass(frozen=True)
class MotorPreset:
    """One Pololu HP micro metal gearmotor, values at the 6 V spec voltage (joint side)."""

    omega_nl: float  # [rad/s] no-load speed
    tau_stall: float  # [N*m] stall torque
    k_t: float  # [N*m/A] torque constant at the joint = tau_stall / stall current
    source: str


# Pololu HP 6 V micro metal gearmotors, stall current 1.6 A for all ratios (Pololu datasheet);
# speeds and stall torques from MODEL.md (midpoint where it gives a range).
MOTOR_PRESETS: dict[str, MotorPreset] = {
    '50:1': MotorPreset(625.0 * _RPM, 0.10, 0.10 / 1.6,
                        'MODEL.md: ~625 RPM, stall 0.09-0.11 N*m (midpoint); Pololu HP 50:1'),
    '75:1': MotorPreset(NO_LOAD_SPEED_6V, 0.127, 0.127 / 1.6,
                        'MODEL.md: 410 RPM, 0.127 N*m; Pololu part 2361 (HP 75:1)'),
    '100:1': MotorPreset(320.0 * _RPM, 0.19, 0.19 / 1.6,
                         'MODEL.md: ~320 RPM, stall 0.17-0.21 N*m (midpoint); Pololu HP 100:1'),
}
_DEFAULT_MOTOR = MOTOR_PRESETS['75:1']


@dataclass(frozen=True)
class RobotParams:
    """Parameters of the reduced-order model; every field in SI units."""

    L: float = 0.182  # [m] link length, MODEL.md (robot as built)
    m: float = 0.054  # [kg] link mass, MODEL.md
    alpha: float = WALL_TILT  # [rad] wall tilt from vertical (20 deg), MODEL.md
    c_x: float = 0.08  # [N] lateral Coulomb drag per link, MODEL.md
    c_y: float = 0.45  # [N] vertical Coulomb drag per link (spine release), MODEL.md
    k_isf: float = 2.0  # [-] inertia scale factor (gearbox reflected inertia), MODEL.md
    g: float = 9.81  # [m/s^2] MODEL.md
    v_supply: float = SUPPLY_VOLTAGE  # [V] 3S LiPo, MODEL.md
    v_motor: float = MOTOR_SPEC_VOLTAGE  # [V] motor spec voltage, MODEL.md
    omega_nl: float = _DEFAULT_MOTOR.omega_nl  # [rad/s] no-load speed at v_motor (75:1)
    tau_stall: float = _DEFAULT_MOTOR.tau_stall  # [N*m] stall torque at v_motor (75:1)
    kp: float = 1.0  # [N*m/rad] PD gain, MODEL.md
    kd: float = 0.1  # [N*m*s/rad] PD gain, MODEL.md
    v_eps: float = 1e-4  # [m/s] drag sign regularisation tanh(v/v_eps), MODEL.md
    slip: float = 0.0  # [m] slip down the wall at re-attachment (robot ~0.005), MODEL.md
    joint_limit: float = JOINT_LIMIT  # [rad] +-90 deg hardware range, MODEL.md
    k_t: float = _DEFAULT_MOTOR.k_t  # [N*m/A] joint-side torque constant (75:1)
    # Joint stops at +-joint_limit (docs/joint_stops_and_slip.md): 'spring_damper' or 'none'
    # ('none' reproduces the model without stops bit for bit).
    joint_stop: str = 'spring_damper'
    stop_stiffness: float = 100.0  # [N*m/rad] ~1 deg deep; docs/joint_stops_and_slip.md
    stop_damping: float = 0.1  # [N*m*s/rad] restitution ~0.45; docs/joint_stops_and_slip.md
    # A re-attachment charges the slip only after a flight whose head rose more than this
    # (spines leave the carpet pile); docs/joint_stops_and_slip.md. 0 = every re-attachment.
    slip_min_rise: float = 1.0e-3  # [m]

    def __post_init__(self) -> None:
        if self.joint_stop not in JOINT_STOP_MODELS:
            raise ParamError(f'joint_stop = {self.joint_stop!r}: must be one of '
                             f'{", ".join(JOINT_STOP_MODELS)}')
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == 'joint_stop':
                continue
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParamError(f'{f.name} = {value!r}: must be a finite number')
        positive = ('L', 'm', 'k_isf', 'g', 'v_supply', 'v_motor', 'omega_nl', 'tau_stall',
                    'v_eps', 'joint_limit', 'k_t')
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ParamError(f'{name} = {getattr(self, name)!r}: must be > 0')
        for name in ('c_x', 'c_y', 'kp', 'kd', 'slip', 'stop_stiffness', 'stop_damping',
                     'slip_min_rise'):
            if getattr(self, name) < 0.0:
                raise ParamError(f'{name} = {getattr(self, name)!r}: must be >= 0')
        if not 0.0 <= self.alpha < math.pi / 2:
            raise ParamError(f'alpha = {self.alpha!r} rad: wall tilt must be in [0, pi/2)')
        if self.joint_limit > math.pi:
            raise ParamError(f'joint_limit = {self.joint_limit!r} rad: must be <= pi')

    @property
    def stops(self) -> bool:
        """Whether the joint stops act (``joint_stop`` is not 'none')."""
        return self.joint_stop != 'none'

    @property
    def inertia(self) -> float:
        """Link moment of inertia about its CoM, ``k_isf*m*L^2/12`` [kg*m^2]."""
        return self.k_isf * self.m * self.L ** 2 / 12.0

    @property
    def g_wall(self) -> float:
        """Gravity in the wall plane, ``g*cos(alpha)`` [m/s^2], along wall -y."""
        return self.g * math.cos(self.alpha)

    @property
    def total_mass(self) -> float:
        """Total robot mass ``3*m`` [kg]."""
        return 3.0 * self.m

    @property
    def v_ratio(self) -> float:
        """Supply over motor spec voltage [-]."""
        return self.v_supply / self.v_motor

    def with_motor(self, motor: str) -> RobotParams:
        """Return a copy with the motor preset ``motor`` ('50:1', '75:1' or '100:1')."""
        preset = motor_preset(motor)
        return replace(self, omega_nl=preset.omega_nl, tau_stall=preset.tau_stall,
                       k_t=preset.k_t)


def motor_preset(motor: str) -> MotorPreset:
    """Return the preset named ``motor``.

    :raises ParamError: for an unknown motor name.
    """
    try:
        return MOTOR_PRESETS[motor]
    except KeyError:
        raise ParamError(f'motor {motor!r} unknown: choose one of '
                         f'{", ".join(MOTOR_PRESETS)}') from None


def default_config_path() -> pathlib.Path:
    """Return the path of the packaged ``robot.yaml`` (source tree or installed share/)."""
    local = pathlib.Path(__file__).resolve().parent.parent / 'config' / CONFIG_NAME
    if local.is_file():
        return local
    from ament_index_python.packages import get_package_share_directory  # only when installed
    return pathlib.Path(get_package_share_directory('trident_sim')) / 'config' / CONFIG_NAME


def _read_yaml(path: pathlib.Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ParamError(f'cannot read parameter file {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ParamError(f'parameter file {path} is not valid YAML: {exc}') from None
    if not isinstance(data, dict) or not isinstance(data.get('robot'), dict):
        raise ParamError(f'parameter file {path} has no "robot:" mapping')
    return data


def load_params(path: str | None = None, motor: str = '75:1', **overrides: float) -> RobotParams:
    """Load :class:`RobotParams` from YAML, apply the motor preset, then ``overrides``.

    :param path: YAML file with a ``robot:`` mapping; the packaged ``robot.yaml`` if None.
    :param motor: motor preset name, '50:1', '75:1' or '100:1'.
    :param overrides: field values [SI] that replace the file's.
    :raises ParamError: for a missing file, an unknown key or a non-physical value.
    """
    file = pathlib.Path(path) if path is not None else default_config_path()
    data = _read_yaml(file)
    values = dict(data['robot'])
    known = {f.name for f in fields(RobotParams)}
    for key in list(values) + list(overrides):
        if key not in known:
            raise ParamError(f'unknown parameter {key!r} (known: {", ".join(sorted(known))})')
    presets = data.get('motors') or {}
    if motor in presets:
        values.update({k: v for k, v in presets[motor].items() if k != 'source'})
    else:
        preset = motor_preset(motor)
        values.update(omega_nl=preset.omega_nl, tau_stall=preset.tau_stall, k_t=preset.k_t)
    values.update(overrides)
    try:
        return RobotParams(**{k: float(v) if isinstance(v, int) and not isinstance(v, bool)
                              else v for k, v in values.items()})
    except TypeError as exc:
        raise ParamError(str(exc)) from None
