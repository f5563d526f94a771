"""Model parameters of Trident Climber (SI units) from the robot file, and motor presets."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields, replace
import math
import re

from trident_common.robot import (
    Robot,
    RobotFileError,
    default_robot,
    load_robot,
    robot_file_path,
)

JOINT_STOP_MODELS = ('spring_damper', 'none')


class ParamError(ValueError):
    """A robot or pulse parameter is non-physical; the message names the parameter."""


@dataclass(frozen=True)
class MotorPreset:
    """One gearmotor of the robot file, at its spec voltage (joint side)."""

    omega_nl: float  # [rad/s] no-load speed
    tau_stall: float  # [N*m] stall torque
    k_t: float  # [N*m/A] torque constant at the joint = tau_stall / stall current
    source: str


def _presets(robot: Robot) -> dict[str, MotorPreset]:
    out = {}
    for p in robot.presets:
        base = f'motor.presets.{p.name}'
        source = '; '.join(robot.source(f'{base}.{f}') for f in ('no_load_speed', 'stall_torque'))
        out[p.name] = MotorPreset(p.no_load_speed, p.stall_torque, p.torque_constant, source)
    return out


_ROBOT = default_robot()
MOTOR_PRESETS: dict[str, MotorPreset] = _presets(_ROBOT)
_DEFAULT_MOTOR = MOTOR_PRESETS[_ROBOT.motor]


@dataclass(frozen=True)
class RobotParams:
    """Parameters of the reduced-order model, SI units; defaults from the robot file."""

    L: float = _ROBOT.link.length  # [m] link length
    m: float = _ROBOT.link.mass  # [kg] link mass
    alpha: float = _ROBOT.wall.tilt  # [rad] wall tilt from vertical
    c_x: float = _ROBOT.drag.lateral  # [N] lateral Coulomb drag per link
    c_y: float = _ROBOT.drag.vertical  # [N] vertical Coulomb drag per link (spine release)
    k_isf: float = _ROBOT.link.inertia_scale  # [-] inertia scale (gearbox reflected inertia)
    g: float = _ROBOT.gravity  # [m/s^2]
    v_supply: float = _ROBOT.supply_voltage  # [V] 3S LiPo
    v_motor: float = _ROBOT.spec_voltage  # [V] motor spec voltage
    omega_nl: float = _DEFAULT_MOTOR.omega_nl  # [rad/s] no-load speed at v_motor
    tau_stall: float = _DEFAULT_MOTOR.tau_stall  # [N*m] stall torque at v_motor
    kp: float = _ROBOT.kp  # [N*m/rad] PD gain
    kd: float = _ROBOT.kd  # [N*m*s/rad] PD gain
    v_eps: float = _ROBOT.drag.velocity_epsilon  # [m/s] drag sign regularisation tanh(v/v_eps)
    slip: float = _ROBOT.slip  # [m] slip down the wall at re-attachment
    joint_limit: float = _ROBOT.joint_limit  # [rad] +- hardware range
    k_t: float = _DEFAULT_MOTOR.k_t  # [N*m/A] joint-side torque constant
    # Joint stops at +-joint_limit (docs/joint_stops_and_slip.md): 'spring_damper' or 'none'
    # ('none' reproduces the model without stops bit for bit).
    joint_stop: str = _ROBOT.joint_stop
    stop_stiffness: float = _ROBOT.stop_stiffness  # [N*m/rad]
    stop_damping: float = _ROBOT.stop_damping  # [N*m*s/rad]
    # A re-attachment charges the slip only after a flight whose head rose more than this
    # (the spines leave the carpet pile); 0 = every re-attachment.
    slip_min_rise: float = _ROBOT.slip_min_rise  # [m]

    @classmethod
    def from_robot(cls, robot: Robot, motor: str | None = None) -> RobotParams:
        """Return the model parameters of ``robot`` with motor preset ``motor`` (installed)."""
        try:
            preset = robot.preset(motor)
        except RobotFileError as err:
            raise ParamError(str(err)) from None
        return cls(L=robot.link.length, m=robot.link.mass, alpha=robot.wall.tilt,
                   c_x=robot.drag.lateral, c_y=robot.drag.vertical,
                   k_isf=robot.link.inertia_scale, g=robot.gravity,
                   v_supply=robot.supply_voltage, v_motor=robot.spec_voltage,
                   omega_nl=preset.no_load_speed, tau_stall=preset.stall_torque,
                   kp=robot.kp, kd=robot.kd, v_eps=robot.drag.velocity_epsilon,
                   slip=robot.slip, joint_limit=robot.joint_limit,
                   k_t=preset.torque_constant, joint_stop=robot.joint_stop,
                   stop_stiffness=robot.stop_stiffness, stop_damping=robot.stop_damping,
                   slip_min_rise=robot.slip_min_rise)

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


PROFILE_NAME = re.compile(r'[a-z][a-z0-9_]*')  # a profile name, not a path (no / or .)
PRINTED = 'printed'  # the robot file as the paper prints it: no overlay


def profile_path(name: str) -> str | None:
    """Return the overlay of robot profile ``name``: ``robot_NAME.yaml`` beside the robot file.

    'printed' is the robot file alone (None). docs/model.md#profiles.

    :raises ParamError: for a profile that is not installed (the known ones named).
    """
    if name == PRINTED:
        return None
    config = robot_file_path().parent
    path = config / f'robot_{name}.yaml'
    if not path.is_file():
        known = sorted(p.stem[len('robot_'):] for p in config.glob('robot_*.yaml'))
        raise ParamError(f'robot profile {name!r} unknown (known: '
                         f'{", ".join([PRINTED, *known])}; or give a robot-file overlay path)')
    return str(path)


def load_params(path: str | None = None, motor: str | None = None,
                **overrides: float) -> RobotParams:
    """Load :class:`RobotParams` from the robot file, an overlay, a motor preset, ``overrides``.

    :param path: a robot-file overlay (partial ``robot.yaml``, see trident_common.robot)
        merged onto the packaged robot and wall files, or a profile name (``paper_fit``,
        ``printed``: :func:`profile_path`); None for the packaged robot alone.
    :param motor: motor preset name ('50:1', '75:1', '100:1'); None: the installed motor.
    :param overrides: :class:`RobotParams` field values [SI] that replace the file's.
    :raises ParamError: for a missing file, an unknown key or a non-physical value.
    """
    known = {f.name for f in fields(RobotParams)}
    for key in overrides:
        if key not in known:
            raise ParamError(f'unknown parameter {key!r} (known: {", ".join(sorted(known))})')
    if path and PROFILE_NAME.fullmatch(path):
        path = profile_path(path)
    try:
        robot = load_robot([path] if path else [])
    except RobotFileError as err:
        raise ParamError(str(err)) from None
    params = RobotParams.from_robot(robot, motor)
    return replace(params, **{k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                              for k, v in overrides.items()})


def overlay_values(path: str | None, names: Sequence[str]) -> dict[str, float]:
    """Return those of ``names`` (RobotParams fields) that an overlay or profile changes.

    A value the overlay sets equal to the packaged robot's is not told apart from an unset
    one (both leave the robot as it is).

    :raises ParamError: as :func:`load_params`.
    """
    if not path:
        return {}
    mine, packaged = load_params(path), load_params(None)
    return {n: getattr(mine, n) for n in names if getattr(mine, n) != getattr(packaged, n)}
