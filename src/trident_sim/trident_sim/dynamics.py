"""Equations of motion of the 3-link chain on the wall (numpy, pure core).

Two formulations live here:

* :func:`newton_euler_stance` / :func:`newton_euler_flight`: the 9x9 Newton-Euler systems of
  docs/model.md (stance, flight), written link by link. They are the reference the tests check.
* :func:`reduced_dynamics`: the same mechanics projected onto the generalised coordinates
  (head position h and link angles theta), batched over a leading axis. Stance solves the 3x3
  mass-matrix system; flight eliminates the head acceleration (Schur complement on the
  diagonal 2x2 head block), also leaving a 3x3. The head reaction follows from whole-chain
  momentum and F_2, F_3 by back-substitution through the links. This is what the integrators
  use: it is the 9x9 solution, only cheaper.

Conventions (docs/model.md#conventions): link i runs from P_i to P_i + L*e_i,
e_i = (cos th_i, sin th_i); the head is P_1; CoM of link i is ``h + sum_j W[i, j]*e_j``; F_i is
the force of link i-1 (the wall for i = 1) on link i at P_i; joint torque tau_k acts +tau_k on
link k+1 and -tau_k on link k.
"""
from __future__ import annotations

import math

import numpy as np

from trident_sim.params import RobotParams
from trident_sim.point_params import PointParams

# Generalised-torque map U (docs/model.md#conventions): Q_theta = U @ tau.
U = np.array([[-1.0, 0.0], [1.0, -1.0], [0.0, 1.0]])


def com_weights(L: float) -> np.ndarray:
    """Return W (3, 3): CoM of link i = head + sum_j W[i, j] e_j."""
    return np.array([[0.5, 0.0, 0.0], [1.0, 0.5, 0.0], [1.0, 1.0, 0.5]]) * L


def hanging_theta() -> np.ndarray:
    """Return the link angles of the straight chain hanging below the head [rad]."""
    return np.full(3, -math.pi / 2)


def joint_angles(theta: np.ndarray) -> np.ndarray:
    """Return relative joint angles (..., 2) ``(th2 - th1, th3 - th2)`` [rad]."""
    theta = np.asarray(theta)
    return theta[..., 1:] - theta[..., :-1]


def link_points(L: float, theta: np.ndarray, head: np.ndarray) -> np.ndarray:
    """Return P_1..P_4 (..., 4, 2) [m] for link angles (..., 3) and head (..., 2)."""
    theta = np.asarray(theta, dtype=float)
    steps = L * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    cum = np.cumsum(steps, axis=-2)
    head = np.asarray(head, dtype=float)[..., None, :]
    return np.concatenate([head, head + cum], axis=-2)


def com_state(L: float, theta: np.ndarray, theta_dot: np.ndarray, head: np.ndarray,
              head_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return CoM positions and velocities (..., 3, 2) of the three links."""
    W = com_weights(L)
    c, s = np.cos(theta), np.sin(theta)
    pos = np.stack([c @ W.T, s @ W.T], axis=-1) + np.asarray(head)[..., None, :]
    vel = np.stack([-(s * theta_dot) @ W.T, (c * theta_dot) @ W.T], axis=-1)
    return pos, vel + np.asarray(head_vel)[..., None, :]


def drag_forces(params: RobotParams, com_vel: np.ndarray, drag: bool) -> np.ndarray:
    """Return the regularised Coulomb drag (..., 3, 2) [N] at each link CoM."""
    if not drag:
        return np.zeros_like(com_vel)
    coef = np.array([params.c_x, params.c_y])
    return -coef * np.tanh(com_vel / params.v_eps)


def energy(params: RobotParams, theta: np.ndarray, theta_dot: np.ndarray, head: np.ndarray,
           head_vel: np.ndarray) -> np.ndarray:
    """Return kinetic plus potential energy [J] (potential zero at wall y = 0)."""
    pos, vel = com_state(params.L, theta, theta_dot, head, head_vel)
    kin = 0.5 * params.m * np.sum(vel ** 2, axis=(-2, -1))
    kin = kin + 0.5 * params.inertia * np.sum(np.asarray(theta_dot) ** 2, axis=-1)
    return kin + params.m * params.g_wall * np.sum(pos[..., 1], axis=-1)


def _moment_rows(params: RobotParams, theta: np.ndarray) -> np.ndarray:
    """Return the coefficients (3, 6) of (Fx1, Fy1, .., Fy3) in the three moment rows."""
    c, s = np.cos(theta), np.sin(theta)
    half = params.L / 2
    rows = np.zeros((3, 6))  # coefficients of (Fx1, Fy1, Fx2, Fy2, Fx3, Fy3)
    for i in range(3):
        for k in (i, i + 1):  # F_i at P_i and -F_{i+1} at P_{i+1}, both with lever L/2
            if k < 3:
                rows[i, 2 * k] += half * (-s[i])
                rows[i, 2 * k + 1] += half * c[i]
    return rows


def _newton_euler(params: RobotParams, theta: np.ndarray, theta_dot: np.ndarray,
                  ext: np.ndarray, tau: np.ndarray, pinned: bool) -> np.ndarray:
    """Build and solve one 9x9 Newton-Euler system.

    Unknowns: ``[th1'', th2'', th3'', u1, u2, Fx2, Fy2, Fx3, Fy3]`` where (u1, u2) is F_1
    (pinned head) or link 1's CoM acceleration (free head). Link-i CoM accelerations are
    written relative to the head (pinned) or to link 1's CoM (free) with lever weights ``V``.
    """
    V = com_weights(params.L)
    if not pinned:
        V = V - V[0]
    c, s = np.cos(theta), np.sin(theta)
    m = params.m
    A = np.zeros((9, 9))
    b = np.zeros(9)
    for i in range(3):
        rx, ry = 2 * i, 2 * i + 1
        A[rx, :3] = m * V[i] * -s
        A[ry, :3] = m * V[i] * c
        b[rx] = m * np.sum(V[i] * c * theta_dot ** 2) + ext[i, 0]
        b[ry] = m * np.sum(V[i] * s * theta_dot ** 2) + ext[i, 1]
        if pinned or i > 0:  # -F_i on link i (F_1 is the wall, absent in flight)
            A[rx, 3 + 2 * i] = A[ry, 4 + 2 * i] = -1.0
        if not pinned:  # + m * a_1, common to every link
            A[rx, 3] = A[ry, 4] = m
        if i < 2:  # +F_{i+1}: link i+1 pulls back on link i
            A[rx, 5 + 2 * i] = A[ry, 6 + 2 * i] = 1.0
    moment = _moment_rows(params, theta)
    if not pinned:
        moment[:, :2] = 0.0
    A[6:, :3] = params.inertia * np.eye(3)
    A[6:, 3:] = moment
    b[6:] = U @ np.asarray(tau, dtype=float)
    return np.linalg.solve(A, b)


def newton_euler_stance(params: RobotParams, theta: np.ndarray, theta_dot: np.ndarray,
                        tau: np.ndarray, drag: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Solve the 9x9 stance system (head pinned) of docs/model.md#stance.

    :param theta: link angles (3,) [rad]; :param theta_dot: link rates (3,) [rad/s].
    :param tau: joint torques (2,) [N*m].
    :return: ``(theta_ddot (3,) [rad/s^2], forces (3, 2) [N])``, forces[i] = F_{i+1}.
    """
    theta = np.asarray(theta, dtype=float)
    theta_dot = np.asarray(theta_dot, dtype=float)
    _, vel = com_state(params.L, theta, theta_dot, np.zeros(2), np.zeros(2))
    ext = drag_forces(params, vel, drag) + np.array([0.0, -params.m * params.g_wall])
    x = _newton_euler(params, theta, theta_dot, ext, tau, pinned=True)
    return x[:3], x[3:].reshape(3, 2)


def newton_euler_flight(params: RobotParams, theta: np.ndarray, theta_dot: np.ndarray,
                        com1_vel: np.ndarray, tau: np.ndarray,
                        drag: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve the 9x9 flight system (head free) of docs/model.md#flight.

    :param com1_vel: velocity (2,) of link 1's CoM [m/s].
    :return: ``(theta_ddot (3,), com1_acc (2,) [m/s^2], forces (3, 2) [N])`` with F_1 = 0.
    """
    theta = np.asarray(theta, dtype=float)
    theta_dot = np.asarray(theta_dot, dtype=float)
    _, rel = com_state(params.L, theta, theta_dot, np.zeros(2), np.zeros(2))
    vel = rel - rel[0] + np.asarray(com1_vel, dtype=float)
    ext = drag_forces(params, vel, drag) + np.array([0.0, -params.m * params.g_wall])
    x = _newton_euler(params, theta, theta_dot, ext, tau, pinned=False)
    forces = np.vstack([np.zeros((1, 2)), x[5:].reshape(2, 2)])
    return x[:3], x[3:5], forces


def solve3(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve batched symmetric 3x3 systems A (N, 3, 3) x = b (N, 3) by the adjugate.

    The mass matrices here are symmetric positive definite and well conditioned; the explicit
    formula is several times faster than ``np.linalg.solve`` on small batches.
    """
    a, bb, c = A[:, 0, 0], A[:, 0, 1], A[:, 0, 2]
    e, f, i = A[:, 1, 1], A[:, 1, 2], A[:, 2, 2]
    k00, k01, k02 = e * i - f * f, c * f - bb * i, bb * f - c * e
    k11, k12, k22 = a * i - c * c, bb * c - a * f, a * e - bb * bb
    det = a * k00 + bb * k01 + c * k02
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty_like(b)
    out[:, 0] = (k00 * b0 + k01 * b1 + k02 * b2) / det
    out[:, 1] = (k01 * b0 + k11 * b1 + k12 * b2) / det
    out[:, 2] = (k02 * b0 + k12 * b1 + k22 * b2) / det
    return out


class ReducedChain:
    """Batched reduced-coordinate dynamics of the chain for one parameter set.

    Planar vectors are complex numbers here (x + i*y): e_j = exp(i*th_j), and
    Im(conj(e_j)*v) is the component of v along e_j' = i*e_j, which keeps the op count (and
    numpy call overhead) low for small batches.
    """

    def __init__(self, params: RobotParams, drag: bool = True) -> None:
        self.params = params
        self.drag = drag
        L, m = params.L, params.m
        self.W = com_weights(L)
        self.S = m * self.W.T @ self.W  # theta-theta mass coefficients (symmetric)
        self.w = self.W.sum(axis=0)  # column sums: head-theta coupling lever arms
        self.mw = m * self.w
        self.eye_i = params.inertia * np.eye(3)

    def solve(self, theta: np.ndarray, theta_dot: np.ndarray, head_vel: np.ndarray,
              tau: np.ndarray, flight: np.ndarray, points: PointParams | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
        """Return ``(theta_ddot (N, 3), head_acc (N, 2), F_1 (N, 2), parts)``.

        ``parts`` carries what :meth:`joint_forces` needs for F_2 and F_3.

        :param points: each point's drag and inertia (trident_sim.point_params); None: the
            chain's parameter set for every point.
        """
        p = self.params if points is None else points
        m = p.m
        e = np.exp(1j * theta)
        ie_td = 1j * e * theta_dot
        hv = head_vel[:, 0] + 1j * head_vel[:, 1]
        vel = hv[:, None] + ie_td @ self.W.T  # CoM velocities (N, 3)
        if self.drag:
            ext = (-p.c_x * np.tanh(vel.real / p.v_eps)
                   + 1j * (-p.c_y * np.tanh(vel.imag / p.v_eps) - m * p.g_wall))
        else:
            ext = np.full(vel.shape, -1j * m * p.g_wall)
        ec = e.conj()
        M = self.S * (e[:, :, None] * ec[:, None, :]).real + self._inertia(points)
        td2 = theta_dot * theta_dot
        etd2 = e * td2
        Q = (ec * (etd2 @ self.S + ext @ self.W)).imag
        Q[:, 0] -= tau[:, 0]
        Q[:, 1] += tau[:, 0] - tau[:, 1]
        Q[:, 2] += tau[:, 1]
        fsum = ext.sum(axis=1)
        cen = etd2 @ self.mw  # centripetal part of sum m*a_i
        B = 1j * e * self.mw  # head-theta coupling as complex (Bx + i By)
        any_flight = bool(np.any(flight))
        if any_flight:
            k = 1.0 / (3.0 * m)
            qh = fsum + cen
            Ms = M - k * (B[:, :, None] * B.conj()[:, None, :]).real
            Qs = Q - k * (B.conj() * qh[:, None]).real
            M = np.where(flight[:, None, None], Ms, M)
            Q = np.where(flight[:, None], Qs, Q)
        tdd = solve3(M, Q)
        chain = (tdd * B).sum(axis=1) - cen  # sum of m*a_i without the head acceleration
        if any_flight:
            acc = np.where(flight, (fsum - chain) / (3.0 * m), 0.0)
            f1 = np.where(flight, 0.0, chain - fsum)
        else:
            acc = np.zeros(len(tdd), complex)
            f1 = chain - fsum
        head_acc = np.stack([acc.real, acc.imag], axis=-1)
        return tdd, head_acc, np.stack([f1.real, f1.imag], axis=-1), (e, td2, ext, acc, f1)

    def joint_forces(self, tdd: np.ndarray, parts: tuple) -> np.ndarray:
        """Return F_1..F_3 (N, 3, 2) by back-substitution: F_{i+1} = F_i + F_ext,i - m a_i."""
        e, td2, ext, acc, f1 = parts
        a = acc[:, None] + ((1j * tdd - td2) * e) @ self.W.T
        f2 = f1 + ext[:, 0] - self.params.m * a[:, 0]
        f3 = f2 + ext[:, 1] - self.params.m * a[:, 1]
        f = np.stack([f1, f2, f3], axis=1)
        return np.stack([f.real, f.imag], axis=-1)

    def accelerations(self, theta: np.ndarray, theta_dot: np.ndarray, head_vel: np.ndarray,
                      tau: np.ndarray, flight: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(theta_ddot (N, 3), head_acc (N, 2), forces (N, 3, 2))``.

        :param theta: (N, 3) [rad]; :param theta_dot: (N, 3) [rad/s].
        :param head_vel: (N, 2) [m/s], ignored for stance points.
        :param tau: joint torques (N, 2) [N*m].
        :param flight: (N,) bool, True where the head is free.
        """
        flight = np.asarray(flight, bool)
        head_vel = np.where(flight[:, None], head_vel, 0.0)
        tdd, head_acc, _, parts = self.solve(theta, theta_dot, head_vel, tau, flight)
        return tdd, head_acc, self.joint_forces(tdd, parts)

    def _inertia(self, points: PointParams | None) -> np.ndarray:
        """Return the link-inertia part of the mass matrix: (3, 3), or (N, 3, 3) per point."""
        return self.eye_i if points is None else points.inertia[:, :, None] * np.eye(3)

    def impact(self, theta: np.ndarray, theta_dot: np.ndarray, head_vel: np.ndarray,
               points: PointParams | None = None) -> np.ndarray:
        """Return link rates after a plastic impact that stops the head (impulse at the head).

        The theta rows of the generalised momentum are unchanged by a head impulse, so
        ``M theta_dot+ = M theta_dot- + B^T h_dot-``.
        """
        e = np.exp(1j * theta)
        M = self.S * (e[:, :, None] * e.conj()[:, None, :]).real + self._inertia(points)
        hv = head_vel[:, 0] + 1j * head_vel[:, 1]
        bt = ((1j * e * self.mw).conj() * hv[:, None]).real
        return theta_dot + solve3(M, bt)
