"""System identification of the model from recorded jumps (pure core; docs/calibration.md).

:func:`calibrate` fits a chosen subset of :data:`FIT_PARAMETERS` with
``scipy.optimize.least_squares``. Residuals: each jump's two joint-angle traces at the
recorded sample times, its two motor currents when recorded (model: motor torque / k_t),
and its head displacements (apex rise, lateral displacement, net rise), each divided by
its measurement noise. Every evaluation simulates all the
jumps in one :class:`~trident_sim.integrator.BatchIntegrator` batch, each from its recorded
starting pose.

The covariance at the solution is cluster-robust, with each jump a cluster:
``B^-1 (sum_j g_j g_j^T) B^-1 * G/(G-1)`` with ``B = J^T J`` and ``g_j = J_j^T r_j``
the gradient of jump j. Within a jump the residuals are not independent (an error in the
recorded starting pose, or in the model, shifts a whole trace), which the textbook
``s^2 (J^T J)^-1`` ignores and then gives intervals several times too narrow. The 95%
intervals use Student's t with G - 1 degrees of freedom (G jumps). docs/calibration.md.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
import math
import time

import numpy as np
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import least_squares
from scipy.stats import t as student_t

from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand, pd_torque_array
from trident_sim.integrator import BatchIntegrator, PulseArrays, rest_state
from trident_sim.params import ParamError, RobotParams
from trident_sim.point_params import PointParams
from trident_sim.studies.recordings import MIN_JUMPS, MeasuredJump

CORRELATED = 0.95  # |correlation| above which two estimates are not separately identified
FLAT = 1e-6  # a Jacobian column this small (relative to the largest) has no effect
START_INSIDE = 0.01  # [typical sizes] least distance of the fit's start from a bound
# A jump whose fitted residual (a head displacement, or a trace's rms) is this many noise
# standard deviations is far outside the noise: the model does not do what the robot did.
OUTLIER = 5.0


class FitError(RuntimeError):
    """The fit cannot give a result: NaN residuals, a failed simulation, no convergence."""


@dataclass(frozen=True)
class FitParameter:
    """One fittable quantity: a RobotParams field, or a scale factor on one."""

    name: str
    field: str  # RobotParams field it sets
    unit: str
    scale: bool  # True: the value multiplies the base value of ``field``
    typical: float  # typical size, the search's unit step (for fields with a zero default)
    lo: float
    hi: float
    description: str

    def value(self, base: RobotParams) -> float:
        """Return this parameter's value in ``base`` (1 for a scale factor)."""
        return 1.0 if self.scale else float(getattr(base, self.field))

    def apply(self, params: RobotParams, base: RobotParams, value: float) -> RobotParams:
        """Return ``params`` with this parameter set to ``value``."""
        v = value * getattr(base, self.field) if self.scale else value
        return replace(params, **{self.field: v})


FIT_PARAMETERS: dict[str, FitParameter] = {p.name: p for p in (
    FitParameter('c_x', 'c_x', 'N', False, 0.08, 0.0, 5.0, 'lateral Coulomb drag per link'),
    FitParameter('c_y', 'c_y', 'N', False, 0.45, 0.0, 5.0, 'vertical Coulomb drag per link'),
    FitParameter('slip', 'slip', 'm', False, 0.005, 0.0, 0.05, 'slip per landing'),
    FitParameter('k_isf', 'k_isf', '-', False, 2.0, 0.2, 20.0, 'inertia scale factor'),
    FitParameter('stall_scale', 'tau_stall', '-', True, 1.0, 0.2, 5.0,
                 'motor stall-torque scale'),
    FitParameter('speed_scale', 'omega_nl', '-', True, 1.0, 0.2, 5.0,
                 'motor no-load-speed scale'),
    FitParameter('kp', 'kp', 'N*m/rad', False, 1.0, 0.01, 50.0, 'effective PD gain Kp'),
    FitParameter('kd', 'kd', 'N*m*s/rad', False, 0.1, 0.0, 5.0, 'effective PD gain Kd'),
    FitParameter('stop_stiffness', 'stop_stiffness', 'N*m/rad', False, 100.0, 1.0, 1e4,
                 'joint-stop stiffness'),
)}
DEFAULT_FIT = ('c_y', 'slip', 'stall_scale')


@dataclass(frozen=True)
class Noise:
    """Measurement noise that weights the residuals (one standard deviation)."""

    joint: float = 0.0025  # [rad] encoder: 910 counts/rev quantisation (2 mrad) + jitter
    head: float = 0.0005  # [m] head displacement from the Vicon markers
    # [A] motor current sensor (docs/calibration.md#the-fit): the CLI estimates it from the
    # scatter at rest before each pulse unless it is given
    current: float = 0.02

    def __post_init__(self) -> None:
        for name in ('joint', 'head', 'current'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ParamError(f'{name} noise = {value!r}: must be finite and > 0')


@dataclass
class Simulated:
    """Model predictions for a list of jumps (same order)."""

    gamma: list[np.ndarray]  # each (K, 2) [rad] at the jump's sample times
    current: list[np.ndarray]  # each (L, 2) [A] motor currents at the jump's current times
    current_weight: list[np.ndarray]  # each (L,) in [0, 1]: tapered to 0 at a landing
    apex_dy: np.ndarray  # (N,) [m] highest head position at the jump's frame times
    net_dx: np.ndarray  # (N,) [m]
    net_dy: np.ndarray  # (N,) [m]


def simulate_jumps(params: RobotParams, jumps: Sequence[MeasuredJump], *, rtol: float = 1e-6,
                   atol: float = 1e-9) -> Simulated:
    """Simulate every jump in one batch from its recorded pose; sample it like the recording.

    :raises FloatingPointError: if the integration fails.
    """
    return simulate_variants([params], jumps, rtol=rtol, atol=atol)[0]


def simulate_variants(variants: Sequence[RobotParams], jumps: Sequence[MeasuredJump], *,
                      rtol: float = 1e-6, atol: float = 1e-9) -> list[Simulated]:
    """Simulate every jump under each parameter set, all in one batch (len(variants) * N points).

    The variants may differ only in :data:`~trident_sim.point_params.POINT_FIELDS` (the
    fittable scalars): a fit's estimate and its finite-difference steps. One batch costs
    about as much as one variant's (the integrator's cost is per step, not per point).

    :raises FloatingPointError: if the integration fails.
    :raises ValueError: if the variants differ in another field.
    """
    n = len(jumps)
    v = len(variants)
    # The whole pulse, rest included, up to the end of the measured rest: the head is not
    # pinned once the command is over. With the rest command the head lifts off again
    # whenever Fy_1 reaches 0 (with c_y >= m*g' a falling link's drag lifts the chain), and
    # may float through the rest, drifting sideways (docs/calibration.md#the-fit).
    pulses = PulseArrays(*(np.tile([getattr(j.pulse, f) for j in jumps], v).astype(float)
                           for f in ('gamma_max', 'omega_c', 'omega_e', 'rest_time')))
    y0 = rest_state(v * n, np.tile(np.array([j.theta0 for j in jumps]), (v, 1)))
    points = None if v == 1 else PointParams.of([p for p in variants for _ in jumps])
    # The recording ends with the rest (recordings.jump_from_samples), so does the simulation:
    # a head still floating then is not followed to its landing. The rest is stepped by the
    # Rosenbrock pair (stiff_rest): the drag holds it stiff, and RK45 would take ~0.1 ms steps
    # through it (docs/calibration.md#speed).
    out = BatchIntegrator(variants[0], rtol=rtol, atol=atol, stiff_rest=True).run(
        pulses, y0, mode='climb', t_max=pulses.breakpoints[:, 2], record=True, points=points)
    sims = []
    for i, params in enumerate(variants):
        gammas, currents, weights = [], [], []
        apex, net = np.zeros(n), np.zeros((n, 2))
        for k, jump in enumerate(jumps):
            row = i * n + k
            tr = out.traces[row]
            y = np.array(tr.y)
            t = np.array(tr.t)
            gammas.append(joint_angles_at(jump.t, t, y))
            currents.append(motor_currents_at(params, jump.pulse, jump.t_current, t, y))
            weights.append(landing_taper(jump.t_current, [te for te, what in out.events[row]
                                                          if what == 'attach']))
            # The model sampled at the recording's marker frames: the highest frame, and
            # the mean over the frames the net displacement was measured on. At an event
            # (two states at one time) the later, post-event state counts.
            keep = np.append(np.diff(t) > 0.0, True)
            t, y = t[keep], y[keep]
            apex[k] = np.max(np.interp(jump.t_head, t, y[:, 1])) - y0[row, 1]
            if jump.t_end.size:
                net[k] = [np.mean(np.interp(jump.t_end, t, y[:, c])) - y0[row, c]
                          for c in (0, 1)]
            else:
                net[k] = out.y[row, 0:2] - y0[row, 0:2]
        sims.append(Simulated(gammas, currents, weights, apex, net[:, 0], net[:, 1]))
    return sims


LANDING_TAPER = 0.01  # [s] current residuals are tapered to 0 over this, either side a landing


def landing_taper(t: np.ndarray, landings: Sequence[float]) -> np.ndarray:
    """Weights (L,) of current samples: 0 at a landing, rising linearly to 1 LANDING_TAPER away.

    A landing's impact steps the joint rates and so the damping term of the motor torque;
    near it a sample's current depends on which side of the impact it falls, which a
    sub-millisecond shift of the model's landing flips. The taper keeps the residuals
    continuous in the parameters as the landing moves (docs/calibration.md#the-fit).
    """
    w = np.ones(t.size)
    for te in landings:
        w = np.minimum(w, np.clip(np.abs(t - te) / LANDING_TAPER, 0.0, 1.0))
    return w


@dataclass
class JumpResiduals:
    """Residuals of one jump: joint-trace RMS [rad] and head displacement errors [m]."""

    source: str
    joint_rms: float  # NaN: the jump has no joint traces
    apex_dy: float
    net_dx: float
    net_dy: float
    current_rms: float = math.nan  # [A] NaN: the jump has no motor currents


def joint_state_at(t_out: np.ndarray, t: np.ndarray, y: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles and rates (K, 2) at ``t_out`` from a run's steps: cubic Hermite.

    The steps are up to milliseconds long; straight lines between them would be off by about
    a milliradian while the joints accelerate, a bias the size of the encoder noise. The
    rates are the Hermite curve's derivative (error O(h^3) against O(h^2) for straight
    lines between the steps' rates). At an event (two samples at one time) the later,
    post-event one is kept. Outside the run the last (first) state holds.
    """
    keep = np.append(np.diff(t) > 0.0, True)
    t, y = t[keep], y[keep]
    g, gd = y[:, 3:5] - y[:, 2:4], y[:, 8:10] - y[:, 7:9]
    if t.size < 2:
        return np.repeat(g[-1:], t_out.size, axis=0), np.repeat(gd[-1:], t_out.size, axis=0)
    spline = CubicHermiteSpline(t, g, gd, axis=0, extrapolate=False)
    tc = np.clip(t_out, t[0], t[-1])
    return spline(tc), spline(tc, 1)


def joint_angles_at(t_out: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Joint angles (K, 2) at ``t_out`` from a run's steps (:func:`joint_state_at`)."""
    return joint_state_at(t_out, t, y)[0]


def motor_currents_at(params: RobotParams, pulse: Pulse, t_out: np.ndarray, t: np.ndarray,
                      y: np.ndarray) -> np.ndarray:
    """Motor currents (K, 2) [A] at local times ``t_out`` of a run: PD torque / k_t.

    The motor torque is a function of the command and the joint state (the PD law clipped
    to the motor's torque-speed envelope, trident_sim.controller), so it is evaluated at the
    interpolated state; the current is that torque over the joint-side torque constant, as
    the firmware and sim_node relate them (MotorState.torque = k_T * current).
    """
    if t_out.size == 0:
        return np.zeros((0, 2))
    g, gd = joint_state_at(t_out, t, y)
    gc, wc = PulseCommand(pulse).sample_array(t_out)
    return pd_torque_array(gc, wc, g, gd, params) / params.k_t


def residual_vector(sim: Simulated, jumps: Sequence[MeasuredJump], noise: Noise) -> np.ndarray:
    """Return the weighted residuals (simulated - measured) / noise of every jump."""
    parts = []
    for k, j in enumerate(jumps):
        parts.append(((sim.gamma[k] - j.gamma) / noise.joint).ravel())
        parts.append(((sim.current[k] - j.current) * sim.current_weight[k][:, None]
                      / noise.current).ravel())
        parts.append(np.array([sim.apex_dy[k] - j.apex_dy, sim.net_dx[k] - j.net_dx,
                               sim.net_dy[k] - j.net_dy]) / noise.head)
    return np.concatenate(parts)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2))) if x.size else math.nan


def per_jump(sim: Simulated, jumps: Sequence[MeasuredJump]) -> list[JumpResiduals]:
    """Return the residuals of each jump, in physical units."""
    return [JumpResiduals(j.source, _rms(sim.gamma[k] - j.gamma),
                          float(sim.apex_dy[k] - j.apex_dy), float(sim.net_dx[k] - j.net_dx),
                          float(sim.net_dy[k] - j.net_dy), _rms(sim.current[k] - j.current))
            for k, j in enumerate(jumps)]


def outliers(residuals: Sequence[JumpResiduals], noise: Noise, limit: float = OUTLIER
             ) -> list[str]:
    """Return a warning for each jump with a residual beyond ``limit`` noise std's.

    Each names the jump and its worst residuals in physical units and in standard
    deviations (docs/calibration.md#uncertainty-and-identifiability).
    """
    out = []
    for r in residuals:
        parts = [('apex rise', r.apex_dy, noise.head, 1e3, 'mm'),
                 ('lateral displacement', r.net_dx, noise.head, 1e3, 'mm'),
                 ('net rise', r.net_dy, noise.head, 1e3, 'mm'),
                 ('joint rms', r.joint_rms, noise.joint, 180.0 / math.pi, 'deg'),
                 ('current rms', r.current_rms, noise.current, 1e3, 'mA')]
        bad = [f'{what} {value * k:+.2f} {unit} ({abs(value) / sd:.0f} sigma)'
               for what, value, sd, k, unit in parts
               if math.isfinite(value) and abs(value) > limit * sd]
        if bad:
            out.append(f'{r.source}: residuals far outside the noise after the fit: '
                       f'{", ".join(bad)}; the model does not follow this jump (a pose that '
                       'was not at rest, a marker swap, a pulse log out of step?)')
    return out


def without_currents(jumps: Sequence[MeasuredJump]) -> list[MeasuredJump]:
    """Return the jumps with their motor currents left out (a kinematics-only fit)."""
    return [replace(j, t_current=np.zeros(0), current=np.zeros((0, 2)),
                    current_rest=np.zeros((0, 2))) for j in jumps]


def current_noise(jumps: Sequence[MeasuredJump]) -> float | None:
    """Estimate the current sensor noise [A]: the pooled scatter at rest before each pulse.

    The robot hangs still for REST_WINDOW before each pulse, the PD law holding it: the
    current is constant there up to the sensor's noise. Each jump's rest samples are taken
    about their own mean (a jump's holding current differs), both motors pooled.
    None if no jump has currents at rest.
    """
    ss, dof = 0.0, 0
    for j in jumps:
        r = j.current_rest
        if r.shape[0] >= 2:
            ss += float(np.sum((r - r.mean(axis=0)) ** 2))
            dof += 2 * (r.shape[0] - 1)
    return math.sqrt(ss / dof) if dof else None


@dataclass
class Calibration:
    """The result of a fit: estimates, uncertainty, identifiability and residuals."""

    names: list[str]
    units: list[str]
    initial: np.ndarray  # (P,) values the fit started from
    estimate: np.ndarray  # (P,)
    std: np.ndarray  # (P,) standard errors (inf: not identifiable)
    correlation: np.ndarray  # (P, P)
    warnings: list[str]
    not_identifiable: list[str]
    before: list[JumpResiduals]
    after: list[JumpResiduals]
    cost_before: float  # 0.5 * sum of squared weighted residuals
    cost_after: float
    reduced_chi2: float
    n_residuals: int
    t95: float  # Student-t quantile of the 95% intervals
    evaluations: int
    elapsed: float  # [s]
    params: RobotParams  # the calibrated robot
    base: RobotParams  # the robot the fit started from
    simulated_before: Simulated = field(repr=False, default=None)  # type: ignore[assignment]
    simulated_after: Simulated = field(repr=False, default=None)  # type: ignore[assignment]

    @property
    def ci95(self) -> np.ndarray:
        """Return (P, 2) 95% confidence intervals."""
        return np.column_stack([self.estimate - self.t95 * self.std,
                                self.estimate + self.t95 * self.std])


def _check_names(fit: Sequence[str]) -> list[FitParameter]:
    if not fit:
        raise ParamError('nothing to fit: name at least one parameter')
    unknown = [n for n in fit if n not in FIT_PARAMETERS]
    if unknown:
        raise ParamError(f'cannot fit {", ".join(unknown)} (choose from '
                         f'{", ".join(FIT_PARAMETERS)})')
    if len(set(fit)) != len(fit):
        raise ParamError(f'a parameter is named twice in {", ".join(fit)}')
    return [FIT_PARAMETERS[n] for n in fit]


# Forward-difference step of the Jacobian, relative (times max(1, |u|)) in the search
# variable u: 1% of a typical size, well above the integrator's jitter and wide enough to
# average over the small steps the hybrid events leave in the residuals.
FD_STEP = 1e-2


def fd_steps(u: np.ndarray, lo: np.ndarray, hi: np.ndarray, rel: float) -> np.ndarray:
    """Return forward-difference steps at ``u``, turned back where they would leave the bounds.

    As least_squares' own '2-point' scheme: ``rel * max(1, |u|)`` with the sign of ``u``,
    the other way where ``u + h`` is beyond ``hi`` (or below ``lo``), and the step actually
    representable in floating point.
    """
    h = rel * np.where(u >= 0.0, 1.0, -1.0) * np.maximum(1.0, np.abs(u))
    out = (u + h > hi) | (u + h < lo)
    h = np.where(out, -h, h)
    return (u + h) - u


def calibrate(base: RobotParams, jumps: Sequence[MeasuredJump], fit: Sequence[str] = DEFAULT_FIT,
              *, noise: Noise | None = None, rtol: float = 1e-6, max_evaluations: int = 200,
              progress: Callable[[int, float], None] | None = None) -> Calibration:
    """Fit ``fit`` (names of :data:`FIT_PARAMETERS`) to the jumps, starting from ``base``.

    :raises ParamError: for an unknown parameter name or too few jumps.
    :raises FitError: NaN residuals, a failed simulation, or no convergence.
    """
    noise = noise or Noise()
    specs = _check_names(fit)
    if len(jumps) < MIN_JUMPS:
        raise ParamError(f'{len(jumps)} jumps: the fit needs at least {MIN_JUMPS}')
    x0 = np.array([p.value(base) for p in specs])
    typical = np.array([p.typical for p in specs])
    # The search variable u = value / typical + 1: least_squares' first trust region is as
    # large as the start vector, which would be nearly zero for a one-parameter fit from a
    # zero start (the packaged slip is 0); the offset makes it at least one typical size.
    lo = np.array([p.lo for p in specs]) / typical + 1.0
    hi = np.array([p.hi for p in specs]) / typical + 1.0
    u0 = np.clip(x0 / typical + 1.0, lo + START_INSIDE, hi - START_INSIDE)
    calls = [0]

    def robot(u: np.ndarray) -> RobotParams:
        p = base
        for spec, value in zip(specs, (u - 1.0) * typical, strict=True):
            p = spec.apply(p, base, float(value))
        return p

    def simulate(*us: np.ndarray) -> list[Simulated]:
        try:
            return simulate_variants([robot(u) for u in us], jumps, rtol=rtol,
                                     atol=rtol * 1e-3)
        except (FloatingPointError, ParamError) as exc:
            where = '; '.join(_describe(specs, (u - 1.0) * typical) for u in us)
            raise FitError(f'simulation failed at {where}: {exc}') from None

    def residuals(sim: Simulated, u: np.ndarray) -> np.ndarray:
        r = residual_vector(sim, jumps, noise)
        if not np.all(np.isfinite(r)):
            at = ('the start: check the recording' if u.tobytes() == u0.tobytes() else
                  _describe(specs, (u - 1.0) * typical))
            raise FitError(f'non-finite residuals at {at}')
        return r

    # u -> (residuals, simulation, Jacobian) of the latest batches: least_squares asks for
    # fun(u) and then jac(u) at the same u, and the result's u was evaluated before.
    evaluated: dict[bytes, tuple[np.ndarray, Simulated, np.ndarray]] = {}

    def evaluate(u: np.ndarray) -> tuple[np.ndarray, Simulated, np.ndarray]:
        key = u.tobytes()
        if key in evaluated:
            return evaluated[key]
        # u and one forward step along each parameter in one batch: it costs about as much
        # as u alone, and least_squares wants the Jacobian at every accepted u (a rejected
        # trial's steps are wasted, but nearly free).
        calls[0] += 1
        steps = fd_steps(u, lo, hi, FD_STEP)
        probes = [u] + [u + np.eye(u.size)[k] * steps[k] for k in range(u.size)]
        sims = simulate(*probes)
        r = residuals(sims[0], u)
        jac = np.column_stack([(residuals(sim, x) - r) / h for sim, x, h
                               in zip(sims[1:], probes[1:], steps, strict=True)])
        if len(evaluated) >= 8:
            evaluated.pop(next(iter(evaluated)))
        evaluated[key] = (r, sims[0], jac)
        if progress is not None:
            progress(calls[0], 0.5 * float(r @ r))
        return evaluated[key]

    started = time.perf_counter()
    r0, sim0, _ = evaluate(u0)
    res = least_squares(lambda u: evaluate(u)[0], u0, jac=lambda u: evaluate(u)[2],
                        bounds=(lo, hi), x_scale=1.0, ftol=1e-4, xtol=1e-4, gtol=1e-6,
                        max_nfev=max_evaluations, method='trf')
    if res.status <= 0:
        raise FitError(f'the fit did not converge in {res.nfev} evaluations '
                       f'({res.message}); at {_describe(specs, (res.x - 1.0) * typical)}')
    m, n = res.fun.size, len(specs)
    if m <= n:
        raise FitError(f'{m} residuals for {n} parameters: record more jumps')
    chi2 = 2.0 * res.cost / (m - n)
    sizes = [2 * j.t.size + 2 * j.t_current.size + 3 for j in jumps]  # residual_vector's
    std_u, corr, warnings, flagged = _uncertainty(res.jac, res.fun, sizes,
                                                  [p.name for p in specs])
    estimate = (res.x - 1.0) * typical
    params = robot(res.x)
    sim1 = evaluate(res.x)[1]
    after = per_jump(sim1, jumps)
    warnings += outliers(after, noise)
    for k, spec in enumerate(specs):
        if (res.active_mask[k] != 0) and spec.name not in flagged:
            warnings.append(f'{spec.name} ended at its bound {estimate[k]:.6g}: the interval '
                            'ignores the bound')
    return Calibration([p.name for p in specs], [p.unit for p in specs],
                       (u0 - 1.0) * typical, estimate, std_u * typical, corr, warnings,
                       flagged, per_jump(sim0, jumps), after, 0.5 * float(r0 @ r0),
                       float(res.cost), chi2, m,
                       float(student_t.ppf(0.975, len(jumps) - 1)), calls[0],
                       time.perf_counter() - started, params, base, sim0, sim1)


def _uncertainty(jac: np.ndarray, r: np.ndarray, sizes: Sequence[int] | None,
                 names: list[str], scale: float = 1.0
                 ) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    """Return cluster-robust standard errors, correlation, warnings, non-identifiable names.

    :param sizes: number of residuals of each jump (consecutive in ``r`` and ``jac``); None:
        the residuals are independent with known standard errors (a table of means), and the
        covariance is ``scale * (J^T J)^-1``.
    """
    n = len(names)
    norms = np.linalg.norm(jac, axis=0)
    flat = norms <= FLAT * max(float(norms.max()), 1e-300)
    warnings, flagged = [], []
    for k in np.flatnonzero(flat):
        flagged.append(names[k])
        warnings.append(f'{names[k]} is not identifiable: it does not change the residuals '
                        '(e.g. no jump reaches the joint stop, or the noise hides it)')
    ok = np.flatnonzero(~flat)
    std = np.full(n, math.inf)
    corr = np.full((n, n), np.nan)
    if ok.size:
        Js = jac[:, ok] / norms[ok]
        bread = np.linalg.pinv(Js.T @ Js, rcond=1e-12, hermitian=True)
        if sizes is None:
            cov = scale * bread / np.outer(norms[ok], norms[ok])
        else:
            edges = np.cumsum([0, *sizes])
            grads = np.array([Js[a:b].T @ r[a:b] for a, b in zip(edges[:-1], edges[1:],
                                                                  strict=True)])
            groups = len(sizes)
            meat = grads.T @ grads * groups / (groups - 1)
            cov = bread @ meat @ bread / np.outer(norms[ok], norms[ok])
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        std[ok] = sd
        c = cov / np.outer(sd, sd)
        corr[np.ix_(ok, ok)] = c
        for a in range(ok.size):
            for b in range(a + 1, ok.size):
                if abs(c[a, b]) > CORRELATED:
                    i, j = names[ok[a]], names[ok[b]]
                    for name in (i, j):
                        if name not in flagged:
                            flagged.append(name)
                    warnings.append(f'{i} and {j} are not separately identifiable: '
                                    f'correlation {c[a, b]:+.3f} (only a combination is '
                                    'determined; fix one or record jumps that separate them)')
    np.fill_diagonal(corr, 1.0)
    return std, corr, warnings, flagged


def _describe(specs: Sequence[FitParameter], values: np.ndarray) -> str:
    return ', '.join(f'{p.name} = {v:.6g} {p.unit}' for p, v in zip(specs, values, strict=True))
