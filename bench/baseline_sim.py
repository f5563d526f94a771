"""Plain baseline for the trident_sim benchmarks: one scipy ``solve_ivp`` run per point.

Every right-hand-side call builds and solves the 9x9 Newton-Euler system of docs/model.md#stance
(:func:`trident_sim.dynamics.newton_euler_stance` / ``newton_euler_flight``), lift-off and apex
are ``solve_ivp`` terminal events, and each command segment is integrated separately so the
PD command is never integrated across a breakpoint. Same state layout (including the two work
integrals), same RK45 method and the same rtol/atol as the batched integrator.

It models what the project models: the joint stops of docs/joint_stops_and_slip.md#joint-stops
(the stop torque :func:`trident_sim.stops.stop_torque` added to the motor torque in both
phases, so it enters the head reaction Fy_1 too; the work integrals count the motor torque
only), unless ``params.joint_stop`` is 'none'. The slip rule only acts at a landing, after the
apex where the baseline ends.

Known difference from the batched integrator: after a lift-off event whose released head
would not rise (spines held in tension) the baseline only re-tests at breakpoints.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.integrate import solve_ivp

from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand, clip_envelope_array
from trident_sim.dynamics import newton_euler_flight, newton_euler_stance
from trident_sim.params import RobotParams
from trident_sim.stops import stop_torque


@dataclass
class BaselineJump:
    apex_dx: float  # [m], NaN without lift-off
    apex_dy: float  # [m]
    liftoff_time: float  # [s]
    apex_time: float  # [s]
    work_signed: float  # [J] to the apex
    n_rhs: int


def _command(cmd: PulseCommand, seg: int, t: float) -> tuple[float, float]:
    p = cmd.pulse
    if seg == 0:
        return p.omega_c * t, p.omega_c
    if seg == 1:
        return cmd.sign * (p.gamma_max - p.omega_e * (t - cmd.t_compress)), -cmd.sign * p.omega_e
    return 0.0, 0.0


def _dynamics(params: RobotParams, cmd: PulseCommand, seg: int, flight: bool, t: float,
              y: np.ndarray, drag: bool) -> tuple[np.ndarray, float]:
    """Return (y_dot, Fy_1) for the 12-state layout of trident_sim.integrator."""
    th, td, hv = y[2:5], y[7:10], y[5:7]
    gc, wc = _command(cmd, seg, t)
    g, gd = th[1:] - th[:-1], td[1:] - td[:-1]
    tc = np.array([params.kp * (gc - g[0]) + params.kd * (wc - gd[0]),
                   params.kp * (-gc - g[1]) + params.kd * (-wc - gd[1])])
    tau = clip_envelope_array(tc, gd, params)
    # the stops act between the links like the motor, but do no motor work (power below)
    acting = tau + np.array([stop_torque(g[0], gd[0], params),
                             stop_torque(g[1], gd[1], params)]) if params.stops else tau
    half = params.L / 2
    c1, s1 = math.cos(th[0]), math.sin(th[0])
    if flight:
        v1 = hv + half * td[0] * np.array([-s1, c1])
        tdd, a1, _ = newton_euler_flight(params, th, td, v1, acting, drag)
        hacc = a1 - half * np.array([-s1 * tdd[0] - c1 * td[0] ** 2,
                                     c1 * tdd[0] - s1 * td[0] ** 2])
        fy1 = 0.0
    else:
        tdd, forces = newton_euler_stance(params, th, td, acting, drag)
        hv, hacc, fy1 = np.zeros(2), np.zeros(2), forces[0, 1]
    power = tau * gd
    return np.concatenate([hv, td, hacc, tdd, [power.sum(), np.maximum(power, 0).sum()]]), fy1


def baseline_jump(params: RobotParams, pulse: Pulse, *, drag: bool = True, rtol: float = 1e-6,
                  atol: float = 1e-9, settle: float = 0.25) -> BaselineJump:
    """Simulate one jump from hanging rest to the apex with plain ``solve_ivp``."""
    cmd = PulseCommand(pulse)
    bps = [cmd.t_compress, cmd.t_extend_end, cmd.duration]
    t_max = cmd.duration + settle
    y = np.zeros(12)
    y[2:5] = -math.pi / 2
    t, seg, flight = 0.0, 0, False
    liftoff = math.nan
    n_rhs = 0

    def rises(t: float, y: np.ndarray) -> bool:
        y0 = y.copy()
        y0[5:7] = 0.0
        return _dynamics(params, cmd, seg, True, t, y0, drag)[0][6] > 0.0

    while True:
        while seg < 3 and bps[seg] <= t:
            seg += 1
        if not flight and _dynamics(params, cmd, seg, False, t, y, drag)[1] <= 0.0 \
                and rises(t, y):
            flight, liftoff = True, t
        t_end = min(bps[seg] if seg < 3 else math.inf, t_max)

        def fun(tt: float, yy: np.ndarray, seg: int = seg, flight: bool = flight) -> np.ndarray:
            return _dynamics(params, cmd, seg, flight, tt, yy, drag)[0]

        def guard(tt: float, yy: np.ndarray, seg: int = seg, flight: bool = flight) -> float:
            if flight:
                return yy[6]
            return _dynamics(params, cmd, seg, False, tt, yy, drag)[1]
        guard.terminal = True
        guard.direction = -1
        sol = solve_ivp(fun, (t, t_end), y, method='RK45', rtol=rtol, atol=atol,
                        events=guard)
        n_rhs += sol.nfev
        if sol.t_events[0].size:
            t, y = float(sol.t_events[0][0]), sol.y_events[0][0]
            if flight:
                return BaselineJump(y[0], y[1], liftoff, t, y[10], n_rhs)
            if rises(t, y):
                flight, liftoff = True, t
            continue
        t, y = float(sol.t[-1]), sol.y[:, -1]
        if t >= t_max:
            return BaselineJump(math.nan, math.nan, liftoff, math.nan, y[10], n_rhs)
