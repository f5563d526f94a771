"""Pulse limits, validation and life cycle shared by the gait node, the sim node and the driver."""
from __future__ import annotations

from dataclasses import dataclass
import enum
import math

from trident_common.robot import default_robot

_ROBOT = default_robot()
JOINT_LIMIT = _ROBOT.joint_limit  # [rad], +- hardware range per joint
MAX_JOINT_SPEED = _ROBOT.max_joint_speed  # [rad/s], installed motor's no-load speed at supply
MAX_REST_TIME = 60.0  # [s], a longer rest is almost certainly a unit mistake
QUEUE_DEPTH = 16  # pulses a backend queues before it rejects more
DISABLED_REASON = 'motors disabled: call /trident/enable'
ESTOP_REASON = 'estop latched: call /trident/enable'


class PulseError(ValueError):
    """A pulse breaks a limit; the message names the field and the limit."""


@dataclass(frozen=True)
class PulseLimits:
    """Limits a pulse is validated against."""

    gamma_max: float = JOINT_LIMIT  # [rad]
    omega_max: float = MAX_JOINT_SPEED  # [rad/s]
    rest_max: float = MAX_REST_TIME  # [s]


@dataclass(frozen=True)
class Pulse:
    """One triangular pulse, SI units; ``omega_c`` is signed (+ = jump left)."""

    gamma_max: float  # [rad]
    omega_c: float  # [rad/s]
    omega_e: float  # [rad/s]
    rest_time: float = 0.0  # [s]
    id: int = 0


def validate_pulse(pulse: Pulse, limits: PulseLimits = PulseLimits()) -> Pulse:
    """Return ``pulse`` unchanged if it is within ``limits``.

    :raises PulseError: naming the first field that is NaN or out of range.
    """
    for field in ('gamma_max', 'omega_c', 'omega_e', 'rest_time'):
        value = getattr(pulse, field)
        if not math.isfinite(value):
            raise PulseError(f'{field} is {value}: must be a finite number')
    if not 0.0 < pulse.gamma_max <= limits.gamma_max + 1e-12:
        raise PulseError(
            f'gamma_max {pulse.gamma_max:.4f} rad ({math.degrees(pulse.gamma_max):.1f} deg) '
            f'outside the joint limit (0, {limits.gamma_max:.4f}] rad '
            f'({math.degrees(limits.gamma_max):.1f} deg)')
    if pulse.omega_c == 0.0:
        raise PulseError('omega_c is 0: its sign sets the direction, it must be non-zero')
    if abs(pulse.omega_c) > limits.omega_max:
        raise PulseError(
            f'|omega_c| {abs(pulse.omega_c):.2f} rad/s exceeds the motor no-load speed '
            f'{limits.omega_max:.2f} rad/s')
    if pulse.omega_e <= 0.0:
        raise PulseError(f'omega_e {pulse.omega_e} rad/s must be > 0')
    if pulse.omega_e > limits.omega_max:
        raise PulseError(
            f'omega_e {pulse.omega_e:.2f} rad/s exceeds the motor no-load speed '
            f'{limits.omega_max:.2f} rad/s')
    if not 0.0 <= pulse.rest_time <= limits.rest_max:
        raise PulseError(f'rest_time {pulse.rest_time} s outside [0, {limits.rest_max}] s')
    return pulse


class PulseState(enum.IntEnum):
    """Pulse life cycle in every backend; values equal the trident_msgs/PulseStatus constants."""

    QUEUED = 0
    COMPRESSING = 1
    EXTENDING = 2
    RESTING = 3
    DONE = 4
    ABORTED = 5
    REJECTED = 6


@dataclass(frozen=True)
class StatusEvent:
    """One state change of one pulse, at backend time ``t`` [s] where the backend knows it."""

    pulse_id: int
    state: PulseState
    reason: str = ''
    t: float = 0.0
