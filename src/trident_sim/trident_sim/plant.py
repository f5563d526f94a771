"""Hybrid stance/flight plant stepped at the controller rate (pure-float math, no numpy loops).

The 1 kHz firmware holds each torque for one period, so :meth:`HybridPlant.step` integrates
``dt`` with the torque held. Inside a step it takes ``ceil(dt / max_substep)`` substeps of
semi-implicit Euler: velocities first, positions with the new velocities, and the regularised
Coulomb drag taken linearly implicit (the mass matrix gains ``h * dD/dv``). With
v_eps = 1e-4 m/s the drag's velocity Jacobian is ~8e4 1/s, which an explicit step of 0.5 ms
would turn into chatter; the implicit term keeps a stuck link stuck at any step size.

Choices left open by the paper and made here (docs/model.md#transitions, #numerics):

* Lift-off is tested at the start of every substep with the held torque, i.e. also right after
  every torque change (so at every command breakpoint). Flight starts when Fy_1 <= 0 and the
  free head would accelerate up the wall; if it would not, flight would end at once (flight
  lasts while the head rises, docs/model.md#flight), so the spines keep holding (in tension).
* The apex is located inside a substep by linear interpolation of the head's vertical
  velocity; the state is interpolated to it, the plastic impact applied, the slip applied as a
  rigid translation down the wall (velocities unchanged), and the rest of the substep is
  integrated in stance without a new lift-off test (prevents a zero-length hop loop).
* Joint stops (docs/joint_stops_and_slip.md): the stop torque of :mod:`trident_sim.stops` is
  evaluated at the start of every substep from the current joint state and added to the held
  motor torque, in stance and in flight. :class:`StopStats` counts contacts, the deepest
  penetration and the contact time.
* Slip only after a flight whose head rose more than ``slip_min_rise`` (one slip per landing).
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from trident_sim.params import RobotParams
from trident_sim.stops import stop_torque

MAX_SUBSTEP = 0.5e-3  # [s] accuracy/speed balance: <1 mm apex error vs the model (tests)
MAX_RATE = 1e4  # [rad/s] link rates beyond this are a blow-up
MAX_SPEED = 1e3  # [m/s] head speeds beyond this are a blow-up


@dataclass
class StopStats:
    """Contact with the joint stops since the plant was made (or :meth:`reset`)."""

    contacts: int = 0  # entries of a joint into its stop
    max_penetration: float = 0.0  # [rad] deepest excursion beyond the joint limit
    contact_time: float = 0.0  # [s] time with a joint beyond the limit (substep resolution)
    in_contact: bool = False

    def update(self, gamma1: float, gamma2: float, limit: float, h: float) -> None:
        """Account one substep of length ``h`` [s] ending at joint angles gamma1, gamma2."""
        depth = max(abs(gamma1), abs(gamma2)) - limit
        if depth > 0.0:
            if not self.in_contact:
                self.contacts += 1
            self.in_contact = True
            self.contact_time += h
            if depth > self.max_penetration:
                self.max_penetration = depth
        else:
            self.in_contact = False


class SimulationError(RuntimeError):
    """The integration produced a non-finite or blown-up state, or got a bad input."""


@dataclass
class PlantState:
    """State of the plant: SI units, wall frame (x right, y up the wall)."""

    t: float = 0.0  # [s]
    phase: str = 'stance'  # 'stance' or 'flight'
    theta: np.ndarray = field(default_factory=lambda: np.full(3, -math.pi / 2))  # [rad]
    theta_dot: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [rad/s]
    head: np.ndarray = field(default_factory=lambda: np.zeros(2))  # [m]
    head_vel: np.ndarray = field(default_factory=lambda: np.zeros(2))  # [m/s]

    @property
    def gamma(self) -> np.ndarray:
        """Relative joint angles (2,) [rad]."""
        return self.theta[1:] - self.theta[:-1]

    @property
    def gamma_dot(self) -> np.ndarray:
        """Relative joint rates (2,) [rad/s]."""
        return self.theta_dot[1:] - self.theta_dot[:-1]


def _solve3(a: list[list[float]], b: list[float]) -> list[float]:
    """Solve a 3x3 system by Cramer's rule (pure floats)."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = a
    k0, k1, k2 = b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0
    det = a0 * k0 + a1 * k1 + a2 * k2
    x0 = (b[0] * k0 + b[1] * (a2 * c1 - a1 * c2) + b[2] * (a1 * b2 - a2 * b1)) / det
    x1 = (b[0] * k1 + b[1] * (a0 * c2 - a2 * c0) + b[2] * (a2 * b0 - a0 * b2)) / det
    x2 = (b[0] * k2 + b[1] * (a1 * c0 - a0 * c1) + b[2] * (a0 * b1 - a1 * b0)) / det
    return [x0, x1, x2]


def _solve3_sym(a: float, b: float, c: float, e: float, f: float, i: float,
                r0: float, r1: float, r2: float) -> tuple[float, float, float]:
    """Solve the symmetric system [[a, b, c], [b, e, f], [c, f, i]] x = r (adjugate)."""
    k00, k01, k02 = e * i - f * f, c * f - b * i, b * f - c * e
    k11, k12, k22 = a * i - c * c, b * c - a * f, a * e - b * b
    det = a * k00 + b * k01 + c * k02
    return ((k00 * r0 + k01 * r1 + k02 * r2) / det, (k01 * r0 + k11 * r1 + k12 * r2) / det,
            (k02 * r0 + k12 * r1 + k22 * r2) / det)


class FloatChain:
    """Chain dynamics in pure-float math for one point (faster than numpy for 3x3 sizes)."""

    def __init__(self, params: RobotParams, drag: bool = True) -> None:
        self.params = params
        self.drag = drag
        L, m = params.L, params.m
        self.W = [[0.5 * L, 0.0, 0.0], [L, 0.5 * L, 0.0], [L, L, 0.5 * L]]
        self.S = [[m * sum(self.W[i][j] * self.W[i][k] for i in range(3)) for k in range(3)]
                  for j in range(3)]
        self.w = [sum(self.W[i][j] for i in range(3)) for j in range(3)]
        self.mg = m * params.g_wall  # [N] link weight in the wall plane

    def accel(self, th: list[float], td: list[float], hv: list[float], t1: float, t2: float,
              h: float, flight: bool) -> tuple[list[float], list[float], float]:
        """Return (theta_ddot, head_acc, Fy_1); drag linearly implicit over ``h`` (0: exact).

        Unrolled for the three links (this runs 1000+ times per simulated second in the node).

        :param th: link angles [rad]; :param td: link rates [rad/s].
        :param hv: head velocity [m/s] (ignored in stance).
        :param t1: joint-1 torque [N*m]; :param t2: joint-2 torque [N*m].
        """
        p = self.params
        m, L = p.m, p.L
        a = 0.5 * L
        (S00, S01, S02), (_, S11, S12), (_, _, S22) = self.S
        w0, w1, w2 = self.w
        cos, sin = math.cos, math.sin
        c0, c1, c2 = cos(th[0]), cos(th[1]), cos(th[2])
        s0, s1, s2 = sin(th[0]), sin(th[1]), sin(th[2])
        d0, d1, d2 = td
        hx, hy = (hv[0], hv[1]) if flight else (0.0, 0.0)
        sd0, sd1, sd2 = s0 * d0, s1 * d1, s2 * d2
        cd0, cd1, cd2 = c0 * d0, c1 * d1, c2 * d2
        mg = self.mg
        kx0 = kx1 = kx2 = ky0 = ky1 = ky2 = 0.0
        if self.drag:
            cx, cy, ve = p.c_x, p.c_y, p.v_eps
            tanh = math.tanh
            tx0 = tanh((hx - a * sd0) / ve)
            ty0 = tanh((hy + a * cd0) / ve)
            tx1 = tanh((hx - L * sd0 - a * sd1) / ve)
            ty1 = tanh((hy + L * cd0 + a * cd1) / ve)
            tx2 = tanh((hx - L * (sd0 + sd1) - a * sd2) / ve)
            ty2 = tanh((hy + L * (cd0 + cd1) + a * cd2) / ve)
            fx0, fx1, fx2 = -cx * tx0, -cx * tx1, -cx * tx2
            fy0, fy1, fy2 = -cy * ty0 - mg, -cy * ty1 - mg, -cy * ty2 - mg
            if h > 0.0:
                gx, gy = h * cx / ve, h * cy / ve
                kx0, kx1, kx2 = gx * (1 - tx0 * tx0), gx * (1 - tx1 * tx1), gx * (1 - tx2 * tx2)
                ky0, ky1, ky2 = gy * (1 - ty0 * ty0), gy * (1 - ty1 * ty1), gy * (1 - ty2 * ty2)
        else:
            fx0 = fx1 = fx2 = 0.0
            fy0 = fy1 = fy2 = -mg
        # sum_i W_ij f_i
        fwx0, fwx1, fwx2 = a * fx0 + L * (fx1 + fx2), a * fx1 + L * fx2, a * fx2
        fwy0, fwy1, fwy2 = a * fy0 + L * (fy1 + fy2), a * fy1 + L * fy2, a * fy2
        sin10, sin20, sin21 = s1 * c0 - c1 * s0, s2 * c0 - c2 * s0, s2 * c1 - c2 * s1
        q0, q1, q2 = d0 * d0, d1 * d1, d2 * d2
        Q0 = S01 * sin10 * q1 + S02 * sin20 * q2 - s0 * fwx0 + c0 * fwy0 - t1
        Q1 = -S01 * sin10 * q0 + S12 * sin21 * q2 - s1 * fwx1 + c1 * fwy1 + t1 - t2
        Q2 = -S02 * sin20 * q0 - S12 * sin21 * q1 - s2 * fwx2 + c2 * fwy2 + t2
        inertia = p.inertia
        A00, A11, A22 = S00 + inertia, S11 + inertia, S22 + inertia
        A01 = S01 * (c0 * c1 + s0 * s1)
        A02 = S02 * (c0 * c2 + s0 * s2)
        A12 = S12 * (c1 * c2 + s1 * s2)
        if h > 0.0 and self.drag:
            aa, al, ll = a * a, a * L, L * L
            X00, Y00 = aa * kx0 + ll * (kx1 + kx2), aa * ky0 + ll * (ky1 + ky2)
            X01, Y01 = al * kx1 + ll * kx2, al * ky1 + ll * ky2
            X02, Y02, X12, Y12 = al * kx2, al * ky2, al * kx2, al * ky2
            X11, Y11, X22, Y22 = aa * kx1 + ll * kx2, aa * ky1 + ll * ky2, aa * kx2, aa * ky2
            A00 += X00 * s0 * s0 + Y00 * c0 * c0
            A11 += X11 * s1 * s1 + Y11 * c1 * c1
            A22 += X22 * s2 * s2 + Y22 * c2 * c2
            A01 += X01 * s0 * s1 + Y01 * c0 * c1
            A02 += X02 * s0 * s2 + Y02 * c0 * c2
            A12 += X12 * s1 * s2 + Y12 * c1 * c2
        bx0, bx1, bx2 = -m * w0 * s0, -m * w1 * s1, -m * w2 * s2
        by0, by1, by2 = m * w0 * c0, m * w1 * c1, m * w2 * c2
        cen_x = m * (w0 * c0 * q0 + w1 * c1 * q1 + w2 * c2 * q2)
        cen_y = m * (w0 * s0 * q0 + w1 * s1 * q1 + w2 * s2 * q2)
        fsx, fsy = fx0 + fx1 + fx2, fy0 + fy1 + fy2
        if flight:
            # Head rows: a diagonal 2x2 block, eliminated by a Schur complement.
            hxx = 3.0 * m + kx0 + kx1 + kx2
            hyy = 3.0 * m + ky0 + ky1 + ky2
            wkx0, wkx1, wkx2 = a * kx0 + L * (kx1 + kx2), a * kx1 + L * kx2, a * kx2
            wky0, wky1, wky2 = a * ky0 + L * (ky1 + ky2), a * ky1 + L * ky2, a * ky2
            ux0, ux1, ux2 = bx0 - s0 * wkx0, bx1 - s1 * wkx1, bx2 - s2 * wkx2
            uy0, uy1, uy2 = by0 + c0 * wky0, by1 + c1 * wky1, by2 + c2 * wky2
            qx, qy = (fsx + cen_x) / hxx, (fsy + cen_y) / hyy
            Q0 -= ux0 * qx + uy0 * qy
            Q1 -= ux1 * qx + uy1 * qy
            Q2 -= ux2 * qx + uy2 * qy
            ix, iy = 1.0 / hxx, 1.0 / hyy
            A00 -= (ux0 * ux0 * ix + uy0 * uy0 * iy)
            A11 -= (ux1 * ux1 * ix + uy1 * uy1 * iy)
            A22 -= (ux2 * ux2 * ix + uy2 * uy2 * iy)
            A01 -= (ux0 * ux1 * ix + uy0 * uy1 * iy)
            A02 -= (ux0 * ux2 * ix + uy0 * uy2 * iy)
            A12 -= (ux1 * ux2 * ix + uy1 * uy2 * iy)
            e0, e1, e2 = _solve3_sym(A00, A01, A02, A11, A12, A22, Q0, Q1, Q2)
            hax = (fsx + cen_x - (ux0 * e0 + ux1 * e1 + ux2 * e2)) * ix
            hay = (fsy + cen_y - (uy0 * e0 + uy1 * e1 + uy2 * e2)) * iy
            return [e0, e1, e2], [hax, hay], 0.0
        e0, e1, e2 = _solve3_sym(A00, A01, A02, A11, A12, A22, Q0, Q1, Q2)
        return [e0, e1, e2], [0.0, 0.0], by0 * e0 + by1 * e1 + by2 * e2 - cen_y - fsy

    def impact(self, th: list[float], td: list[float], hv: list[float]) -> list[float]:
        """Return link rates after the plastic impact that stops the head."""
        p = self.params
        c = [math.cos(v) for v in th]
        s = [math.sin(v) for v in th]
        M = [[self.S[j][k] * (c[j] * c[k] + s[j] * s[k]) + (p.inertia if j == k else 0.0)
              for k in range(3)] for j in range(3)]
        bt = [p.m * self.w[j] * (-s[j] * hv[0] + c[j] * hv[1]) for j in range(3)]
        dv = _solve3(M, bt)
        return [td[j] + dv[j] for j in range(3)]


class HybridPlant:
    """Three-link chain on the wall, stepped with zero-order-hold joint torques."""

    def __init__(self, params: RobotParams, state: PlantState | None = None,
                 max_substep: float = MAX_SUBSTEP, drag: bool = True) -> None:
        self.params = params
        self.max_substep = max_substep
        self.chain = FloatChain(params, drag)
        self.events: list[tuple[float, str]] = []
        self.stop_stats = StopStats()
        self._lift_y = math.nan  # head y at the latest lift-off [m]
        self.set_state(state if state is not None else PlantState())

    def with_params(self, params: RobotParams) -> HybridPlant:
        """Return a plant with ``params`` that carries on this one's state, events and stats."""
        plant = HybridPlant(params, self.state, self.max_substep, self.chain.drag)
        plant.events, plant.stop_stats, plant._lift_y = self.events, self.stop_stats, self._lift_y
        return plant

    def set_state(self, state: PlantState) -> None:
        """Replace the plant state (e.g. a new starting pose)."""
        self._t = float(state.t)
        self._flight = state.phase == 'flight'
        self._th = [float(v) for v in state.theta]
        self._td = [float(v) for v in state.theta_dot]
        self._hp = [float(v) for v in state.head]
        self._hv = [float(v) for v in state.head_vel] if self._flight else [0.0, 0.0]

    @property
    def state(self) -> PlantState:
        """Return a copy of the current state."""
        return PlantState(self._t, 'flight' if self._flight else 'stance', np.array(self._th),
                          np.array(self._td), np.array(self._hp), np.array(self._hv))

    def joint_readings(self) -> tuple[float, float, float, float]:
        """Return ``(gamma1, gamma2, gamma1_dot, gamma2_dot)`` as floats (fast path)."""
        th, td = self._th, self._td
        return th[1] - th[0], th[2] - th[1], td[1] - td[0], td[2] - td[1]

    def head_point(self) -> tuple[float, float]:
        """Return the head point P1 (x, y) [m], wall frame."""
        return self._hp[0], self._hp[1]

    def theta1(self) -> float:
        """Return the link-1 angle [rad]."""
        return self._th[0]

    def head_reaction(self, tau: tuple[float, float] = (0.0, 0.0)) -> float:
        """Return Fy_1 [N], the wall force on the head along wall +y (stance), at ``tau``."""
        return self.chain.accel(self._th, self._td, self._hv, tau[0], tau[1], 0.0, False)[2]

    def step(self, dt: float, tau: np.ndarray) -> PlantState:
        """Integrate ``dt`` [s] with joint torques ``tau`` (2,) [N*m] held; return the state.

        :raises SimulationError: for a non-finite input or a non-physical result; the state is
            then left as it was before the call.
        """
        self.advance(dt, float(tau[0]), float(tau[1]))
        return self.state

    def advance(self, dt: float, t1: float, t2: float) -> None:
        """:meth:`step` without building the returned state (the 1 kHz loop's fast path).

        :raises SimulationError: as :meth:`step`.
        """
        if not (math.isfinite(t1) and math.isfinite(t2)):
            raise SimulationError(f'joint torque is not finite: ({t1}, {t2})')
        if not (math.isfinite(dt) and dt > 0.0):
            raise SimulationError(f'step dt = {dt!r} s: must be finite and > 0')
        saved = (self._t, self._flight, self._th[:], self._td[:], self._hp[:], self._hv[:],
                 len(self.events))
        n = max(1, math.ceil(dt / self.max_substep - 1e-9))
        h = dt / n
        t_end = self._t + dt
        try:
            for _ in range(n):
                if self._flight:
                    self._flight_substep(t1, t2, h)
                else:
                    self._stance_substep(t1, t2, h, True)
            ok = self._finite()
        except (ValueError, OverflowError, ZeroDivisionError):  # math on inf/NaN, det = 0
            ok = False
        self._t = t_end
        if not ok:
            (self._t, self._flight, self._th, self._td, self._hp, self._hv, n_ev) = saved
            del self.events[n_ev:]
            raise SimulationError(f'non-physical state after t = {saved[0]:.4f} s '
                                  f'(rates {self._td}): integration blew up')

    def _finite(self) -> bool:
        td, hv = self._td, self._hv
        # One sum: any NaN or inf (or inf - inf) in the state makes it non-finite.
        if not math.isfinite(sum(self._th) + sum(td) + sum(self._hp) + sum(hv)):
            return False
        return (max(abs(td[0]), abs(td[1]), abs(td[2])) < MAX_RATE
                and max(abs(hv[0]), abs(hv[1])) < MAX_SPEED)

    def _accel(self, t1: float, t2: float, h: float, flight: bool
               ) -> tuple[list[float], list[float], float]:
        return self.chain.accel(self._th, self._td, self._hv, t1, t2, h, flight)

    def _with_stops(self, t1: float, t2: float) -> tuple[float, float]:
        """Add the joint-stop torques at the current state to the motor torques."""
        p = self.params
        if not p.stops:
            return t1, t2
        th, td = self._th, self._td
        return (t1 + stop_torque(th[1] - th[0], td[1] - td[0], p),
                t2 + stop_torque(th[2] - th[1], td[2] - td[1], p))

    def _track_stops(self, h: float) -> None:
        th = self._th
        self.stop_stats.update(th[1] - th[0], th[2] - th[1], self.params.joint_limit, h)

    def _stance_substep(self, t1: float, t2: float, h: float, allow_liftoff: bool) -> None:
        s1, s2 = self._with_stops(t1, t2)
        tdd, _, f1y = self._accel(s1, s2, h, False)
        if allow_liftoff and f1y <= 0.0 and self._accel(s1, s2, h, True)[1][1] > 0.0:
            self._flight = True
            self._hv = [0.0, 0.0]
            self._lift_y = self._hp[1]
            self.events.append((self._t, 'liftoff'))
            self._flight_substep(t1, t2, h)
            return
        for j in range(3):
            self._td[j] += h * tdd[j]
            self._th[j] += h * self._td[j]
        self._t += h
        self._track_stops(h)

    def _flight_substep(self, t1: float, t2: float, h: float) -> None:
        tdd, hacc, _ = self._accel(*self._with_stops(t1, t2), h, True)
        old = (self._th[:], self._td[:], self._hp[:], self._hv[:])
        vy0 = self._hv[1]
        for j in range(3):
            self._td[j] += h * tdd[j]
            self._th[j] += h * self._td[j]
        for j in range(2):
            self._hv[j] += h * hacc[j]
            self._hp[j] += h * self._hv[j]
        vy1 = self._hv[1]
        if vy1 > 0.0:
            self._t += h
            self._track_stops(h)
            return
        f = vy0 / (vy0 - vy1) if vy0 > 0.0 else 0.0
        for now, before in zip((self._th, self._td, self._hp, self._hv), old, strict=True):
            for j in range(len(now)):
                now[j] = before[j] + f * (now[j] - before[j])
        self._t += f * h
        self._track_stops(f * h)
        self.events.append((self._t, 'apex'))
        self._attach()
        if (1.0 - f) * h > 1e-12:
            self._stance_substep(t1, t2, (1.0 - f) * h, False)

    def _attach(self) -> None:
        """Plastic impact stopping the head, then the slip if the flight rose enough."""
        self._td = self.chain.impact(self._th, self._td, self._hv)
        self._hv = [0.0, 0.0]
        p = self.params
        rise = self._hp[1] - self._lift_y
        if p.slip_min_rise == 0.0 or not rise <= p.slip_min_rise:
            self._hp[1] -= p.slip
        self._flight = False
        self.events.append((self._t, 'attach'))
