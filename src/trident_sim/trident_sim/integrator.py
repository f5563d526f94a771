"""Batched hybrid Dormand-Prince 5(4) integrator for many jumps at once (numpy).

Every point of a batch carries its own time, step size, phase (stance/flight) and command
segment; one loop iteration advances every unfinished point by one attempted step, so numpy
works on arrays of points rather than on one jump at a time. The tableau, error norm and step
controller are scipy's ``RK45`` (same rtol/atol meaning as ``solve_ivp``), and steps are cut at
every command breakpoint so the discontinuous PD command is never integrated across.

Events and the choices the paper leaves open (docs/model.md#transitions):

* Lift-off: Fy_1 falling through 0 inside a step is located on the 4th-order dense output by
  the Illinois method (each trial evaluates the dynamics); Fy_1 is also evaluated right after
  each breakpoint with the new command. Flight starts only if the free head would then
  accelerate up the wall: otherwise flight would end at once (it lasts while the head rises),
  so the spines keep holding in tension, and the test is repeated after every step while
  Fy_1 <= 0.
* Apex: the head's vertical velocity falling through 0, located on the dense output.
* Re-attachment (``mode='climb'``): plastic impact at the head (impulse at the head only), then
  the slip applied as a rigid translation down the wall with the velocities kept, but only
  after a flight whose head rose more than ``params.slip_min_rise`` (one slip per landing;
  docs/joint_stops_and_slip.md).
* Joint stops (docs/joint_stops_and_slip.md): a passive torque added to the motor torque in the
  equations of motion of both phases (not in the motor work). Its onset is not an event: the
  step controller shortens the steps where the stop's damping switches in. The deepest
  penetration and the contact time are taken from the accepted steps' end points (trapezoid
  on the in-contact indicator), also with ``joint_stop: none``, where nothing pushes back.
* The rest (``stiff_rest=True``; calibrate's choice): from the end of the extension the command
  is constant, and what is left is stiff: a link held by the wall's regularised Coulomb drag
  (slope C/v_eps, thousands of N*s/m) limits an explicit step to about 0.1 ms however smooth
  the motion, and a head that floats through a 0.3 s rest costs thousands of steps. There the
  points are stepped by Shampine's linearly implicit Rosenbrock pair (MATLAB's ``ode23s``:
  order 2, an order-3 error estimate, L-stable) with a finite-difference Jacobian, whose steps
  follow the tolerance instead; events are located on its continuous extension.
* State layout (declared once, :data:`IDX`): head x, y; theta 1..3; head vx, vy;
  theta_dot 1..3; signed and positive motor work. The work integrals are part of the error
  norm, as they are for the ``solve_ivp`` baseline.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import itertools
import math

import numpy as np
from scipy.integrate import RK45

from trident_sim.controller import clip_envelope_array, pd_pair
from trident_sim.dynamics import ReducedChain
from trident_sim.params import RobotParams
from trident_sim.plant import FloatChain
from trident_sim.point_params import PointParams
from trident_sim.stops import penetration, stop_torque, stop_torque_array

NY = 12
IDX = {'head': slice(0, 2), 'theta': slice(2, 5), 'head_vel': slice(5, 7),
       'theta_dot': slice(7, 10), 'work': slice(10, 12)}
_A, _B, _C, _E, _P = RK45.A, RK45.B, RK45.C, RK45.E, RK45.P
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0  # scipy RK45 step controller
ROOT_ITER = 60  # Illinois iterations; converges to |dt| < 1e-12 s in far fewer
SEG_DONE = 3
SMALL_BATCH = 16  # up to this many points the pure-float RHS beats numpy call overhead
# ode23s (Shampine & Reichelt 1997): W = I - h*D*J; its error estimate is of order 3
ROS_D = 1.0 / (2.0 + math.sqrt(2.0))
ROS_E32 = 6.0 + math.sqrt(2.0)
# Columns of the Jacobian: theta and the velocities; the head position (translation) and the
# work integrals do not enter the right-hand side.
JAC_COLS = np.arange(2, 10)
JAC_STEP = 1e-8  # relative finite-difference step; 1e-4 of v_eps for the rates


@dataclass
class PulseArrays:
    """Pulse parameters of a batch of points, SI, each (N,)."""

    gamma_max: np.ndarray
    omega_c: np.ndarray
    omega_e: np.ndarray
    rest_time: np.ndarray

    @property
    def breakpoints(self) -> np.ndarray:
        """Return (N, 3): end of compression, end of extension, end of rest [s]."""
        t1 = self.gamma_max / np.abs(self.omega_c)
        t2 = t1 + self.gamma_max / self.omega_e
        return np.stack([t1, t2, t2 + self.rest_time], axis=-1)


@dataclass
class Context:
    """Per-point command data gathered for the points one call works on."""

    pulses: PulseArrays
    bp: np.ndarray  # (n, 3) breakpoints [s]
    seg: np.ndarray  # (n,) command segment
    flight: np.ndarray  # (n,) bool
    params: PointParams | None = None  # per-point values; None: the integrator's params
    _lists: tuple | None = None

    def as_lists(self) -> tuple:
        """Per-point values as Python lists (cached: one step evaluates the RHS 7 times)."""
        if self._lists is None:
            pl = self.pulses
            self._lists = (self.seg.tolist(), self.flight.tolist(), pl.gamma_max.tolist(),
                           pl.omega_c.tolist(), pl.omega_e.tolist(), self.bp[:, 0].tolist())
        return self._lists


@dataclass
class Trace:
    """Time series of one point (recorded when ``record=True``)."""

    t: list[float] = field(default_factory=list)
    y: list[np.ndarray] = field(default_factory=list)
    seg: list[int] = field(default_factory=list)
    flight: list[bool] = field(default_factory=list)


@dataclass
class BatchOutcome:
    """Final states and event times of a batch, each array (N, ...)."""

    t: np.ndarray
    y: np.ndarray
    flight: np.ndarray
    liftoff_time: np.ndarray
    apex_time: np.ndarray
    apex_y: np.ndarray  # state at the apex, NaN if none
    timed_out: np.ndarray
    events: list[list[tuple[float, str]]]
    traces: list[Trace] | None
    n_steps: np.ndarray
    stop_depth: np.ndarray  # (N,) deepest joint penetration beyond the limit [rad]
    stop_time: np.ndarray  # (N,) time with a joint beyond the limit [s]


def rest_state(n: int, theta: np.ndarray | None = None,
               head: np.ndarray | None = None) -> np.ndarray:
    """Return (n, NY) states at rest (hanging straight unless ``theta`` is given)."""
    y = np.zeros((n, NY))
    y[:, IDX['theta']] = -math.pi / 2 if theta is None else theta
    if head is not None:
        y[:, IDX['head']] = head
    return y


class BatchIntegrator:
    """Integrate batches of pulses through stance, lift-off, flight and apex."""

    def __init__(self, params: RobotParams, *, drag: bool = True, rtol: float = 1e-6,
                 atol: float = 1e-9, stiff_rest: bool = False) -> None:
        """Make an integrator for ``params``.

        :param stiff_rest: step the rest (command segments after the extension) with the
            linearly implicit Rosenbrock pair instead of RK45 (module docstring).
        """
        self.params = params
        self.drag = drag
        self.stiff_rest = stiff_rest
        self.chain = ReducedChain(params, drag)
        self.float_chain = FloatChain(params, drag)
        self.rtol, self.atol = rtol, atol

    # -- dynamics ---------------------------------------------------------------------------
    def command(self, t: np.ndarray, ctx: Context) -> tuple[np.ndarray, np.ndarray]:
        """Return commanded (gamma_c, omega_cmd) of joint 1 at local times ``t``."""
        pulses, seg = ctx.pulses, ctx.seg
        comp, ext = seg == 0, seg == 1
        sign = np.sign(pulses.omega_c)
        gc = np.where(comp, pulses.omega_c * t, 0.0)
        gc = np.where(ext, sign * (pulses.gamma_max - pulses.omega_e * (t - ctx.bp[:, 0])), gc)
        wc = np.where(comp, pulses.omega_c, np.where(ext, -sign * pulses.omega_e, 0.0))
        return gc, wc

    def point_params(self, ctx: Context) -> RobotParams | PointParams:
        """Return the parameters of the points of ``ctx``: theirs, or the integrator's."""
        return self.params if ctx.params is None else ctx.params

    def torques(self, t: np.ndarray, y: np.ndarray, ctx: Context
                ) -> tuple[np.ndarray, np.ndarray]:
        """Return the motor-clipped PD torques (N, 2) and joint rates (N, 2)."""
        p = self.point_params(ctx)
        gc, wc = self.command(t, ctx)
        th, td = y[:, 2:5], y[:, 7:10]
        g = th[:, 1:] - th[:, :-1]
        gd = td[:, 1:] - td[:, :-1]
        cmd = np.stack([gc, -gc], axis=1)  # joint 2 mirrored
        rate = np.stack([wc, -wc], axis=1)
        return clip_envelope_array(p.kp * (cmd - g) + p.kd * (rate - gd), gd, p), gd

    def rhs(self, t: np.ndarray, y: np.ndarray, ctx: Context
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(y_dot (N, NY), Fy_1 (N,), tau (N, 2))``."""
        if len(t) <= SMALL_BATCH:
            return self._rhs_floats(t, y, ctx)
        tau, gd = self.torques(t, y, ctx)
        hv = np.where(ctx.flight[:, None], y[:, 5:7], 0.0)
        tdd, hacc, f1, _ = self.chain.solve(y[:, 2:5], y[:, 7:10], hv,
                                            self.with_stops(tau, y, gd, ctx), ctx.flight,
                                            ctx.params)
        power = tau * gd
        ydot = np.empty_like(y)
        ydot[:, 0:2] = hv
        ydot[:, 2:5] = y[:, 7:10]
        ydot[:, 5:7] = hacc
        ydot[:, 7:10] = tdd
        ydot[:, 10] = power[:, 0] + power[:, 1]
        ydot[:, 11] = np.maximum(power[:, 0], 0.0) + np.maximum(power[:, 1], 0.0)
        return ydot, f1[:, 1], tau

    def with_stops(self, tau: np.ndarray, y: np.ndarray, gd: np.ndarray,
                   ctx: Context) -> np.ndarray:
        """Return motor plus joint-stop torques (N, 2); ``tau`` itself without stops."""
        if not self.params.stops:
            return tau
        g = y[:, 3:5] - y[:, 2:4]
        return tau + stop_torque_array(g, gd, self.point_params(ctx))

    def _rhs_floats(self, t: np.ndarray, y: np.ndarray, ctx: Context
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`rhs` point by point in pure floats: cheaper than numpy calls for few points."""
        stops = self.params.stops
        if ctx.params is None:
            per_point = itertools.repeat((self.params, self.float_chain), len(t))
        else:
            chains = ctx.params.per_variant('float_chain',
                                            lambda v: (v, FloatChain(v, self.drag)))
            per_point = (chains[w] for w in ctx.params.which.tolist())
        rows, fys, taus = [], [], []
        for tk, yk, seg, fl, gm, wcp, we, t1, (p, fc) in zip(t.tolist(), y.tolist(),
                                                             *ctx.as_lists(), per_point,
                                                             strict=True):
            if seg == 0:
                gc, wc = wcp * tk, wcp
            elif seg == 1:
                sign = 1.0 if wcp > 0.0 else -1.0
                gc, wc = sign * (gm - we * (tk - t1)), -sign * we
            else:
                gc = wc = 0.0
            gd1, gd2 = yk[8] - yk[7], yk[9] - yk[8]
            ta, tb = pd_pair(gc, wc, yk[3] - yk[2], yk[4] - yk[3], gd1, gd2, p)
            hv = yk[5:7] if fl else [0.0, 0.0]
            if stops:
                sa = ta + stop_torque(yk[3] - yk[2], gd1, p)
                sb = tb + stop_torque(yk[4] - yk[3], gd2, p)
                tdd, hacc, f1y = fc.accel(yk[2:5], yk[7:10], hv, sa, sb, 0.0, fl)
            else:
                tdd, hacc, f1y = fc.accel(yk[2:5], yk[7:10], hv, ta, tb, 0.0, fl)
            pa, pb = ta * gd1, tb * gd2
            rows.append(hv + yk[7:10] + hacc + tdd + [pa + pb, max(pa, 0.0) + max(pb, 0.0)])
            fys.append(f1y)
            taus.append((ta, tb))
        return np.array(rows), np.array(fys), np.array(taus)

    def forces(self, t: np.ndarray, y: np.ndarray, ctx: Context
               ) -> tuple[np.ndarray, np.ndarray]:
        """Return joint forces F_1..F_3 (N, 3, 2) [N] and motor torques (N, 2) [N*m]."""
        tau, gd = self.torques(t, y, ctx)
        hv = np.where(ctx.flight[:, None], y[:, 5:7], 0.0)
        tdd, _, _, parts = self.chain.solve(y[:, 2:5], y[:, 7:10], hv,
                                            self.with_stops(tau, y, gd, ctx), ctx.flight,
                                            ctx.params)
        return self.chain.joint_forces(tdd, parts), tau

    # -- main loop --------------------------------------------------------------------------
    def run(self, pulses: PulseArrays, y0: np.ndarray, *, mode: str = 'apex',
            t_max: np.ndarray | float | None = None, flight0: np.ndarray | None = None,
            record: bool = False, max_iter: int = 1_000_000,
            progress: Callable[[int], None] | None = None,
            points: PointParams | None = None) -> BatchOutcome:
        """Integrate every point from local time 0 until its end condition.

        :param mode: 'apex' stops at the first apex; 'climb' re-attaches at each apex and
            stops once the command is over and the head holds.
        :param points: each point's own :data:`~trident_sim.point_params.POINT_FIELDS`
            (the other fields must be this integrator's); None: ``params`` for all.
        :param t_max: per-point bound on local time [s] (default: pulse end + 0.25 s).
        :param progress: called with the number of finished points whenever it changes.
        :raises FloatingPointError: on a non-finite state or too many steps.
        """
        if points is not None and len(points) != len(y0):
            raise ValueError(f'{len(points)} point parameter sets for {len(y0)} points')
        run = _Run(self, pulses, y0, mode, t_max, flight0, record, points)
        finished = 0
        for _ in range(max_iter):
            act = np.flatnonzero(~run.done)
            if progress is not None and len(y0) - act.size != finished:
                finished = len(y0) - act.size
                progress(finished)
            if act.size == 0:
                break
            run.iterate(act)
        else:
            raise FloatingPointError(f'no convergence after {max_iter} steps')
        return BatchOutcome(run.t, run.y, run.flight, run.liftoff, run.apex_t, run.apex_y,
                            run.timed_out, run.events, run.traces, run.n_steps,
                            run.stop_depth, run.stop_time)

    def attach(self, idx: np.ndarray, y: np.ndarray, flight: np.ndarray,
               rise: np.ndarray, points: PointParams | None = None) -> None:
        """Plastic impact at the head, then the slip if the flight rose ``rise`` [m] enough.

        :param points: the parameters of the points ``idx`` (None: the integrator's).
        """
        y[idx, 7:10] = self.chain.impact(y[idx, 2:5], y[idx, 7:10], y[idx, 5:7], points)
        y[idx, 5:7] = 0.0
        slip = self.params.slip if points is None else points.slip[:, 0]
        y[idx, 1] -= np.where(slips(rise, self.params), slip, 0.0)
        flight[idx] = False

    @staticmethod
    def skip_zero_segments(seg: np.ndarray, t: np.ndarray, bp: np.ndarray,
                           idx: np.ndarray) -> None:
        """Advance past zero-length segments (e.g. no rest) so each point's segment is right."""
        for _ in range(3):
            more = idx[(seg[idx] < SEG_DONE) & (bp[idx, np.minimum(seg[idx], 2)] <= t[idx])]
            if more.size == 0:
                return
            seg[more] += 1

    def initial_step(self, t: np.ndarray, y: np.ndarray, f: np.ndarray, ctx: Context,
                     t_max: np.ndarray) -> np.ndarray:
        """Hairer's initial step selection, as scipy's ``select_initial_step``, batched."""
        scale = self.atol + np.abs(y) * self.rtol
        d0 = _rms(y / scale)
        d1 = _rms(f / scale)
        h0 = np.where((d0 < 1e-5) | (d1 < 1e-5), 1e-6, 0.01 * d0 / np.maximum(d1, 1e-300))
        h0 = np.minimum(h0, t_max - t)
        f1 = self.rhs(t + h0, y + h0[:, None] * f, ctx)[0]
        d2 = _rms((f1 - f) / scale) / h0
        big = np.maximum(d1, d2)
        h1 = np.where(big <= 1e-15, np.maximum(1e-6, h0 * 1e-3),
                      (0.01 / np.maximum(big, 1e-300)) ** 0.2)
        return np.minimum(np.minimum(100 * h0, h1), t_max - t)

    @staticmethod
    def dense(y0: np.ndarray, h: np.ndarray, K: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Evaluate scipy RK45's 4th-order dense output at fractions ``theta`` of the steps.

        :param K: the 7 stage derivatives (7, n, NY), or their product with RK45.P
            (n, NY, 4) from :meth:`dense_coefficients` when evaluating repeatedly.
        """
        Q = K if K.shape[-1] == 4 else BatchIntegrator.dense_coefficients(K)  # NY != 4
        powers = np.stack([theta, theta ** 2, theta ** 3, theta ** 4], axis=-1)
        return y0 + h[:, None] * np.einsum('nyk,nk->ny', Q, powers)

    @staticmethod
    def dense_coefficients(K: np.ndarray) -> np.ndarray:
        """Return the dense-output coefficients (n, NY, 4) of stages K (7, n, NY)."""
        return np.tensordot(K, _P, axes=(0, 0))

    @staticmethod
    def root(g: Callable[[np.ndarray], np.ndarray], g0: np.ndarray,
             g1: np.ndarray) -> np.ndarray:
        """Illinois method for g(theta) = 0 on [0, 1], batched (g0 > 0 >= g1).

        Returns the right end of the final bracket: the first point at or past the crossing.
        """
        a, b = np.zeros(g0.size), np.ones(g0.size)
        ga, gb = np.array(g0, float), np.array(g1, float)
        side = np.zeros(g0.size, int)
        for _ in range(ROOT_ITER):
            if np.all(b - a < 1e-10):  # of the step: < 1e-12 s for steps up to 10 ms
                break
            denom = np.where(gb != ga, gb - ga, -1.0)
            c = np.clip(b - gb * (b - a) / denom, a, b)
            c = np.where((c <= a) | (c >= b), 0.5 * (a + b), c)
            gc = g(c)
            pos = gc > 0.0
            a, b = np.where(pos, c, a), np.where(pos, b, c)
            ga_new = np.where(pos, gc, np.where(side == -1, ga / 2, ga))
            gb_new = np.where(pos, np.where(side == 1, gb / 2, gb), gc)
            side = np.where(pos, 1, -1)
            ga, gb = ga_new, gb_new
        return b


class _Run:
    """Mutable per-batch state of one :meth:`BatchIntegrator.run` call."""

    def __init__(self, integ: BatchIntegrator, pulses: PulseArrays, y0: np.ndarray, mode: str,
                 t_max: np.ndarray | float | None, flight0: np.ndarray | None,
                 record: bool, points: PointParams | None = None) -> None:
        if mode not in ('apex', 'climb'):
            raise ValueError(f'mode {mode!r}: must be apex or climb')
        n = len(y0)
        self.integ, self.pulses, self.mode, self.points = integ, pulses, mode, points
        self.bp = pulses.breakpoints
        bound = self.bp[:, 2] + 0.25 if t_max is None else t_max
        self.t_max = np.array(np.broadcast_to(bound, (n,)), dtype=float)
        self.t = np.zeros(n)
        self.y = np.array(y0, dtype=float)
        self.flight = np.zeros(n, bool) if flight0 is None else np.array(flight0, bool)
        self.seg = np.zeros(n, int)
        self.liftoff = np.full(n, np.nan)
        self.apex_t = np.full(n, np.nan)
        self.apex_y = np.full((n, NY), np.nan)
        self.events: list[list[tuple[float, str]]] = [[] for _ in range(n)]
        self.traces = [Trace() for _ in range(n)] if record else None
        self.done = np.zeros(n, bool)
        self.timed_out = np.zeros(n, bool)
        self.n_steps = np.zeros(n, int)
        self.lift_y = np.full(n, np.nan)  # head y at the latest lift-off [m]
        self.stop_depth = penetration(self.joint_angles(self.y), integ.params).max(axis=1)
        self.stop_time = np.zeros(n)
        self.rejected = np.zeros(n, bool)
        self.f = np.zeros((n, NY))
        self.fy = np.zeros(n)
        every = np.arange(n)
        integ.skip_zero_segments(self.seg, self.t, self.bp, every)
        self.refresh(every)
        self.try_liftoff(every)
        self.refresh(every)
        if self.traces is not None:
            self.record(every)
        self.h = integ.initial_step(self.t, self.y, self.f, self.context(every), self.t_max)

    @staticmethod
    def joint_angles(y: np.ndarray) -> np.ndarray:
        return y[:, 3:5] - y[:, 2:4]

    def context(self, idx: np.ndarray, flight: np.ndarray | None = None) -> Context:
        fl = self.flight[idx] if flight is None else flight
        points = None if self.points is None else self.points.take(idx)
        return Context(_take(self.pulses, idx), self.bp[idx], self.seg[idx], fl, points)

    def rhs_at(self, idx: np.ndarray, t: np.ndarray, y: np.ndarray,
               flight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.integ.rhs(t, y, self.context(idx, flight))

    def refresh(self, idx: np.ndarray) -> None:
        """Re-evaluate f and Fy_1 at the current states of ``idx``."""
        self.f[idx], self.fy[idx], _ = self.rhs_at(idx, self.t[idx], self.y[idx])

    def rises(self, idx: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Return whether a head released at (t, y) would accelerate up the wall."""
        y0 = y.copy()
        y0[:, 5:7] = 0.0
        return self.rhs_at(idx, t, y0, np.ones(idx.size, bool))[0][:, 6] > 0.0

    def try_liftoff(self, idx: np.ndarray) -> None:
        """Start flight for stance points of ``idx`` with Fy_1 <= 0 whose head would rise."""
        cand = idx[~self.flight[idx] & (self.fy[idx] <= 0.0)]
        if cand.size == 0:
            return
        go = cand[self.rises(cand, self.t[cand], self.y[cand])]
        self.start_flight(go)

    def start_flight(self, idx: np.ndarray) -> None:
        if idx.size == 0:
            return
        self.flight[idx] = True
        self.y[idx, 5:7] = 0.0
        first = idx[np.isnan(self.liftoff[idx])]
        self.liftoff[first] = self.t[first]
        self.lift_y[idx] = self.y[idx, 1]
        for k in idx:
            self.events[k].append((float(self.t[k]), 'liftoff'))
        self.refresh(idx)
        if self.traces is not None:
            self.record(idx)  # the flight side of the lift-off instant

    def iterate(self, act: np.ndarray) -> None:
        """Attempt one step for every point in ``act`` and process what it reaches."""
        if self.integ.stiff_rest:
            rest = self.seg[act] >= 2
            if np.any(rest):
                self.iterate_stiff(act[rest])
                act = act[~rest]
                if act.size == 0:
                    return
        integ = self.integ
        t0, y0, f0, h, t_next, t_bp, ctx = self.step_start(act)
        hit = h >= t_next - t0
        n = act.size
        K = np.empty((7, n, NY))
        K[0] = f0
        flat = K.reshape(7, n * NY)
        hc = h[:, None]
        for s in range(1, 6):
            dy = (_A[s, :s] @ flat[:s]).reshape(n, NY)
            K[s] = integ.rhs(t0 + _C[s] * h, y0 + hc * dy, ctx)[0]
        y1 = y0 + hc * (_B @ flat[:6]).reshape(n, NY)
        t1 = np.where(hit, t_next, t0 + h)
        K[6], fy1, tau1 = integ.rhs(t1, y1, ctx)
        scale = integ.atol + np.maximum(np.abs(y0), np.abs(y1)) * integ.rtol
        err = _rms(hc * (_E @ flat).reshape(n, NY) / scale)
        ok = self.control(act, h, err, y1, 0.2)
        if not np.any(ok):
            return
        K, y0, h = K[:, ok], y0[ok], t1[ok] - t0[ok]  # the step taken (to a breakpoint)

        def dense(m: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
            Qm = integ.dense_coefficients(K[:, m])
            return lambda c: integ.dense(y0[m], h[m], Qm, c)
        self.accept(act[ok], t0[ok], y0, t1[ok], y1[ok], dense, K[6], fy1[ok],
                    hit[ok] & (t1[ok] == t_bp[ok]))

    def step_start(self, act: np.ndarray) -> tuple[np.ndarray, ...]:
        """Return t, y, f, the step to try, its latest end, the breakpoints, the context.

        A step ends at the point's next breakpoint or its t_max at the latest.
        """
        t0 = self.t[act]
        seg = self.seg[act]
        t_bp = np.where(seg < SEG_DONE, self.bp[act, np.minimum(seg, 2)], np.inf)
        t_next = np.minimum(t_bp, self.t_max[act])
        h = np.minimum(self.h[act], t_next - t0)
        return t0, self.y[act], self.f[act], h, t_next, t_bp, self.context(act)

    def control(self, act: np.ndarray, h: np.ndarray, err: np.ndarray, y1: np.ndarray,
                exponent: float) -> np.ndarray:
        """Set the next step sizes of ``act`` (scipy's controller); return the accepted mask.

        :raises FloatingPointError: on an accepted non-finite state.
        """
        ok = err < 1.0
        grow = np.minimum(MAX_FACTOR, SAFETY * np.maximum(err, 1e-300) ** -exponent)
        grow = np.where(self.rejected[act], np.minimum(1.0, grow), grow)
        shrink = np.maximum(MIN_FACTOR, SAFETY * np.where(err > 0, err, 1.0) ** -exponent)
        self.h[act] = h * np.where(ok, grow, shrink)
        self.rejected[act] = ~ok
        bad = ok & ~np.all(np.isfinite(y1), axis=1)
        if np.any(bad):
            k = act[bad][0]
            raise FloatingPointError(f'non-finite state after t = {self.t[k]:.6f} s')
        self.n_steps[act[ok]] += 1
        return ok

    def jacobian(self, act: np.ndarray, t: np.ndarray, y: np.ndarray,
                 f: np.ndarray) -> np.ndarray:
        """Return d(y_dot)/dy (n, NY, NY) at (t, y) by forward differences, in one RHS call."""
        n, c = act.size, JAC_COLS.size
        eps = JAC_STEP * np.maximum(1.0, np.abs(y[:, JAC_COLS]))  # (n, c)
        ys = np.repeat(y[None], c, axis=0)  # (c, n, NY)
        ys[np.arange(c), :, JAC_COLS] += eps.T
        fs = self.rhs_at(np.tile(act, c), np.tile(t, c), ys.reshape(c * n, NY))[0]
        jac = np.zeros((n, NY, NY))
        jac[:, :, JAC_COLS] = ((fs.reshape(c, n, NY) - f[None]) / eps.T[:, :, None]
                               ).transpose(1, 2, 0)
        return jac

    def iterate_stiff(self, act: np.ndarray) -> None:
        """One Rosenbrock (ode23s) step of the points ``act`` in the rest, then as :meth:`iterate`.

        The command is constant there, so the right-hand side does not depend on t (no
        df/dt term). W = I - h*D*J is inverted once per step and serves the three stages.
        """
        integ = self.integ
        t0, y0, f0, h, t_next, t_bp, ctx = self.step_start(act)
        hit = h >= t_next - t0
        hc = h[:, None]
        w = np.eye(NY) - (ROS_D * h)[:, None, None] * self.jacobian(act, t0, y0, f0)
        w_inv = np.linalg.inv(w)

        def solve(b: np.ndarray) -> np.ndarray:
            return np.einsum('nij,nj->ni', w_inv, b)
        k1 = solve(f0)
        f1 = integ.rhs(t0 + 0.5 * h, y0 + 0.5 * hc * k1, ctx)[0]
        k2 = solve(f1 - k1) + k1
        y1 = y0 + hc * k2
        t1 = np.where(hit, t_next, t0 + h)
        f2, fy1, _ = integ.rhs(t1, y1, ctx)
        k3 = solve(f2 - ROS_E32 * (k2 - f1) - 2.0 * (k1 - f0))
        scale = integ.atol + np.maximum(np.abs(y0), np.abs(y1)) * integ.rtol
        err = _rms(hc / 6.0 * (k1 - 2.0 * k2 + k3) / scale)
        ok = self.control(act, h, err, y1, 1.0 / 3.0)
        if not np.any(ok):
            return
        y0, h, k1, k2 = y0[ok], t1[ok] - t0[ok], k1[ok], k2[ok]

        def dense(m: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
            # ode23s' continuous extension (Shampine & Reichelt 1997)
            def at(c: np.ndarray) -> np.ndarray:
                a = (c * (1.0 - c) / (1.0 - 2.0 * ROS_D))[:, None]
                b = (c * (c - 2.0 * ROS_D) / (1.0 - 2.0 * ROS_D))[:, None]
                return y0[m] + h[m, None] * (a * k1[m] + b * k2[m])
            return at
        self.accept(act[ok], t0[ok], y0, t1[ok], y1[ok], dense, f2[ok], fy1[ok],
                    hit[ok] & (t1[ok] == t_bp[ok]))

    def accept(self, acc: np.ndarray, t0: np.ndarray, y0: np.ndarray, t1: np.ndarray,
               y1: np.ndarray, dense: Callable[[np.ndarray], Callable[[np.ndarray], np.ndarray]],
               f1: np.ndarray, fy1: np.ndarray, at_bp: np.ndarray) -> None:
        """Commit accepted steps, cutting them at a located apex or lift-off."""
        integ = self.integ
        h = t1 - t0
        fl = self.flight[acc]
        t_end, y_end = t1.copy(), y1.copy()
        cut = np.zeros(acc.size, bool)
        lift = np.zeros(acc.size, bool)
        apex = fl & (y1[:, 6] <= 0.0)
        if np.any(apex):
            m = np.flatnonzero(apex)
            at = dense(m)
            th = integ.root(lambda c: at(c)[:, 6], y0[m, 6], y1[m, 6])
            t_end[m] = t0[m] + th * h[m]
            y_end[m] = at(th)
            cut[m] = True
        fresh = ~fl & (fy1 <= 0.0) & (self.fy[acc] > 0.0)
        if np.any(fresh):
            m = np.flatnonzero(fresh)
            idx = acc[m]
            at = dense(m)

            def fy_at(c: np.ndarray) -> np.ndarray:
                return self.rhs_at(idx, t0[m] + c * h[m], at(c))[1]

            th = integ.root(fy_at, self.fy[idx], fy1[m])
            tc = t0[m] + th * h[m]
            yc = at(th)
            up = self.rises(idx, tc, yc)
            t_end[m[up]], y_end[m[up]] = tc[up], yc[up]
            cut[m[up]] = True
            lift[m[up]] = True
        self.track_stops(acc, t_end - t0, y0, y_end)
        self.t[acc], self.y[acc] = t_end, y_end
        self.f[acc], self.fy[acc] = f1, fy1
        if np.any(cut):
            self.refresh(acc[cut])
        if self.traces is not None:
            self.record(acc)
        self.start_flight(acc[lift])
        # Still pinned in tension (Fy_1 <= 0 but the head would not rise): retest each step.
        tension = ~fl & ~lift & (fy1 <= 0.0)
        if np.any(tension):
            self.try_liftoff(acc[tension])
        if np.any(apex):
            self.reach_apex(acc[apex])
        live = ~self.done[acc] & at_bp & ~cut
        if np.any(live):
            self.cross_breakpoint(acc[live])
        rest = acc[~self.done[acc]]
        if self.mode == 'climb':
            fin = rest[(self.seg[rest] >= SEG_DONE) & ~self.flight[rest]]
            self.done[fin] = True
        out = rest[~self.done[rest] & (self.t[rest] >= self.t_max[rest])]
        self.timed_out[out] = True
        self.done[out] = True

    def track_stops(self, acc: np.ndarray, h: np.ndarray, y0: np.ndarray,
                    y1: np.ndarray) -> None:
        """Update the deepest stop penetration and the contact time over accepted steps."""
        p = self.integ.params
        d0 = penetration(self.joint_angles(y0), p).max(axis=1)
        d1 = penetration(self.joint_angles(y1), p).max(axis=1)
        self.stop_depth[acc] = np.maximum(self.stop_depth[acc], d1)
        self.stop_time[acc] += 0.5 * h * ((d0 > 0.0).astype(float) + (d1 > 0.0))

    def reach_apex(self, idx: np.ndarray) -> None:
        first = idx[np.isnan(self.apex_t[idx])]
        self.apex_t[first] = self.t[first]
        self.apex_y[first] = self.y[first]
        for k in idx:
            self.events[k].append((float(self.t[k]), 'apex'))
        if self.mode == 'apex':
            self.done[idx] = True
            return
        self.integ.attach(idx, self.y, self.flight, self.y[idx, 1] - self.lift_y[idx],
                          None if self.points is None else self.points.take(idx))
        for k in idx:
            self.events[k].append((float(self.t[k]), 'attach'))
        self.refresh(idx)
        if self.traces is not None:
            self.record(idx)

    def cross_breakpoint(self, idx: np.ndarray) -> None:
        """Enter the next command segment and test lift-off with the new command."""
        self.seg[idx] += 1
        self.integ.skip_zero_segments(self.seg, self.t, self.bp, idx)
        self.refresh(idx)
        self.try_liftoff(idx)

    def record(self, idx: np.ndarray) -> None:
        """Append the current states of ``idx`` to their traces (forces come later, batched)."""
        if self.traces is None:
            return
        for k in idx:
            tr = self.traces[k]
            tr.t.append(float(self.t[k]))
            tr.y.append(self.y[k].copy())
            tr.seg.append(int(self.seg[k]))
            tr.flight.append(bool(self.flight[k]))


def slips(rise: np.ndarray | float, params: RobotParams) -> np.ndarray | bool:
    """Whether a landing after a flight that rose ``rise`` [m] re-engages the spines (slips).

    docs/joint_stops_and_slip.md: hops below ``slip_min_rise`` leave the spines in the carpet.
    A flight of unknown rise (e.g. started in flight) counts as a landing.
    """
    rise = np.asarray(rise, float)
    return ~(rise <= params.slip_min_rise) | (params.slip_min_rise == 0.0)


def _take(p: PulseArrays, idx: np.ndarray) -> PulseArrays:
    return PulseArrays(p.gamma_max[idx], p.omega_c[idx], p.omega_e[idx], p.rest_time[idx])


def _rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(x ** 2, axis=1))
