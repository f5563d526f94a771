"""Triangular pulse generator and the 1 kHz PD law with the DC-motor torque-speed envelope."""
from __future__ import annotations

import enum
import math

import numpy as np

from trident_common.pulse import Pulse
from trident_sim.params import ParamError, RobotParams


class Phase(enum.Enum):
    """Phase of the commanded pulse."""

    COMPRESSING = 1
    EXTENDING = 2
    RESTING = 3
    DONE = 4


def check_pulse_physical(pulse: Pulse) -> None:
    """Check the fields a model needs (finite, gamma_max > 0, omega_c != 0, omega_e > 0).

    Unlike :func:`trident_common.pulse.validate_pulse` this allows gamma_max beyond the
    hardware joint limit, which the design study needs (up to 140 deg).

    :raises ParamError: naming the offending field.
    """
    for name in ('gamma_max', 'omega_c', 'omega_e', 'rest_time'):
        value = getattr(pulse, name)
        if not math.isfinite(value):
            raise ParamError(f'{name} = {value!r}: must be a finite number')
    if not 0.0 < pulse.gamma_max <= math.pi:
        raise ParamError(f'gamma_max = {pulse.gamma_max!r} rad: must be in (0, pi]')
    if pulse.omega_c == 0.0:
        raise ParamError('omega_c = 0.0 rad/s: must be non-zero (its sign sets the direction)')
    if pulse.omega_e <= 0.0:
        raise ParamError(f'omega_e = {pulse.omega_e!r} rad/s: must be > 0')
    if pulse.rest_time < 0.0:
        raise ParamError(f'rest_time = {pulse.rest_time!r} s: must be >= 0')


class PulseCommand:
    """Commanded joint-1 angle of one pulse; joint 2 is commanded mirrored (-gamma_c).

    Compress from 0 to ``sign(omega_c)*gamma_max`` at ``|omega_c|``, extend back to 0 at
    ``omega_e``, rest for ``rest_time``. ``omega_cmd`` is the time derivative of gamma_c, so
    while extending it is ``-sign(omega_c)*omega_e`` (docs/model.md#command; the paper writes
    -omega_E for the positive direction). Segments are closed on the left: at a breakpoint the
    later one holds.
    """

    def __init__(self, pulse: Pulse) -> None:
        check_pulse_physical(pulse)
        self.pulse = pulse
        self.sign = 1.0 if pulse.omega_c > 0.0 else -1.0
        self.t_compress = pulse.gamma_max / abs(pulse.omega_c)  # [s]
        self.t_extend_end = self.t_compress + pulse.gamma_max / pulse.omega_e  # [s]
        self.duration = self.t_extend_end + pulse.rest_time  # [s]
        bps = [self.t_compress, self.t_extend_end]
        if pulse.rest_time > 0.0:
            bps.append(self.duration)
        self.breakpoints: tuple[float, ...] = tuple(bps)

    def sample(self, t: float) -> tuple[float, float, Phase]:
        """Return ``(gamma_c [rad], omega_cmd [rad/s], phase)`` at time ``t`` [s] from start."""
        p = self.pulse
        if t < self.t_compress:
            t = max(t, 0.0)
            return p.omega_c * t, p.omega_c, Phase.COMPRESSING
        if t < self.t_extend_end:
            rate = -self.sign * p.omega_e
            return self.sign * p.gamma_max + rate * (t - self.t_compress), rate, Phase.EXTENDING
        if t < self.duration:
            return 0.0, 0.0, Phase.RESTING
        return 0.0, 0.0, Phase.DONE

    def sample_array(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(gamma_c, omega_cmd)`` arrays at times ``t`` [s], as :meth:`sample`."""
        t = np.asarray(t, dtype=float)
        p = self.pulse
        comp = t < self.t_compress
        ext = ~comp & (t < self.t_extend_end)
        rate = -self.sign * p.omega_e
        gc = np.where(comp, p.omega_c * np.maximum(t, 0.0),
                      np.where(ext, self.sign * p.gamma_max + rate * (t - self.t_compress),
                               0.0))
        return gc, np.where(comp, p.omega_c, np.where(ext, rate, 0.0))


def clip_envelope(tau: float, gamma_dot: float, params: RobotParams) -> float:
    """Clip a commanded torque [N*m] to the linear DC-motor envelope at joint speed [rad/s]."""
    slope = params.tau_stall / params.omega_nl
    top = params.v_ratio * params.tau_stall
    # Conditionals rather than min/max: this runs twice per 1 kHz period in the node.
    if gamma_dot > 0.0:
        t_max, t_min = top - slope * gamma_dot, -top
        t_max = t_max if t_max > 0.0 else 0.0
    else:
        t_max, t_min = top, -(top + slope * gamma_dot)
        t_min = t_min if t_min < 0.0 else 0.0
    return t_max if tau > t_max else (t_min if tau < t_min else tau)


def pd_pair(gamma_c: float, omega_cmd: float, g1: float, g2: float, gd1: float, gd2: float,
            params: RobotParams) -> tuple[float, float]:
    """Pure-float PD law for both joints (joint 2 mirrored), clipped to the motor envelope."""
    t1 = params.kp * (gamma_c - g1) + params.kd * (omega_cmd - gd1)
    t2 = params.kp * (-gamma_c - g2) + params.kd * (-omega_cmd - gd2)
    return clip_envelope(t1, gd1, params), clip_envelope(t2, gd2, params)


def pd_torque(gamma_c: float, omega_cmd: float, gamma: np.ndarray, gamma_dot: np.ndarray,
              params: RobotParams) -> np.ndarray:
    """Return the joint torques (2,) [N*m] of the PD law, joint 2 mirrored, motor-clipped.

    :param gamma_c: commanded joint-1 angle [rad]; joint 2 is commanded ``-gamma_c``.
    :param omega_cmd: commanded joint-1 rate [rad/s].
    :param gamma: joint angles (2,) [rad].
    :param gamma_dot: joint rates (2,) [rad/s].
    """
    return np.array(pd_pair(gamma_c, omega_cmd, float(gamma[0]), float(gamma[1]),
                            float(gamma_dot[0]), float(gamma_dot[1]), params))


def pd_torque_array(gamma_c: np.ndarray, omega_cmd: np.ndarray, gamma: np.ndarray,
                    gamma_dot: np.ndarray, params: RobotParams) -> np.ndarray:
    """Vectorised :func:`pd_torque`: torques (K, 2) [N*m] for (K,) commands, (K, 2) states."""
    cmd = np.stack([gamma_c, -gamma_c], axis=1)
    rate = np.stack([omega_cmd, -omega_cmd], axis=1)
    tau = params.kp * (cmd - gamma) + params.kd * (rate - gamma_dot)
    return clip_envelope_array(tau, gamma_dot, params)


def clip_envelope_array(tau: np.ndarray, gamma_dot: np.ndarray,
                        params: RobotParams) -> np.ndarray:
    """Vectorised :func:`clip_envelope` for arrays of torques and joint speeds."""
    slope = params.tau_stall / params.omega_nl
    top = params.v_ratio * params.tau_stall
    t_max = np.maximum(0.0, top - slope * np.maximum(gamma_dot, 0.0))
    t_min = -np.maximum(0.0, top + slope * np.minimum(gamma_dot, 0.0))
    return np.minimum(np.maximum(tau, t_min), t_max)
