"""Joint stops at the hardware limits: a one-sided, stiff, damped contact (pure core).

docs/joint_stops_and_slip.md gives the model and the choice of its constants. Beyond the limit
by a penetration ``d = |gamma| - joint_limit > 0`` the stop pushes the joint back with

    tau_stop = -sgn(gamma) * max(0, k*d + c*d_dot),   d_dot = sgn(gamma) * gamma_dot

a Kelvin-Voigt spring-damper that can push but never pull (the clip at 0 lets the links
separate freely when the spring is relaxing faster than the damper allows). It is a passive
torque between the two links of the joint, like the motor's, so it enters the equations of
motion through the same map ``U``; it does no motor work.
"""
from __future__ import annotations

import numpy as np

from trident_sim.params import RobotParams


def stop_torque(gamma: float, gamma_dot: float, params: RobotParams) -> float:
    """Return the stop torque [N*m] on one joint at angle [rad] and rate [rad/s] (floats)."""
    lim = params.joint_limit
    if gamma > lim:
        push = params.stop_stiffness * (gamma - lim) + params.stop_damping * gamma_dot
        return -push if push > 0.0 else 0.0
    if gamma < -lim:
        push = params.stop_stiffness * (-lim - gamma) - params.stop_damping * gamma_dot
        return push if push > 0.0 else 0.0
    return 0.0


def stop_torque_array(gamma: np.ndarray, gamma_dot: np.ndarray,
                      params: RobotParams) -> np.ndarray:
    """Vectorised :func:`stop_torque` for arrays of joint angles and rates (same shape)."""
    sign = np.sign(gamma)
    depth = np.abs(gamma) - params.joint_limit
    push = params.stop_stiffness * depth + params.stop_damping * sign * gamma_dot
    return np.where(depth > 0.0, -sign * np.maximum(push, 0.0), 0.0)


def penetration(gamma: np.ndarray, params: RobotParams) -> np.ndarray:
    """Return how far each joint is beyond the limit [rad] (0 inside the range)."""
    return np.maximum(np.abs(gamma) - params.joint_limit, 0.0)
