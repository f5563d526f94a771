"""Single jumps and continuous climbing with the hybrid model (pure core).

:func:`simulate_jump` runs one pulse from the hanging rest pose to the first apex;
:func:`simulate_climb` runs a sequence of pulses, each from the state the previous one left
(re-attached, after its rest time), with plastic re-attachment and slip at every apex.
Both use :class:`trident_sim.integrator.BatchIntegrator` with one point; the sweep uses it with
many.

Choices left open by the paper (docs/model.md#efficiency, #numerics):

* A pulse that does not lift off is integrated until ``t_max`` (default: pulse end + 0.25 s)
  and reported with ``lifted_off = False``, zero displacement, efficiency 0 and specific
  resistance inf.
* Efficiency uses g (not g cos alpha), as the paper writes it: ``eta = 3 m g dy_apex / W``
  with W the signed motor work from pulse start to the apex; NaN when W <= 0.
* ``net_dy`` is the head rise after re-attachment and slip (single jump: apex rise - slip,
  where the slip is charged only if the apex rise exceeds ``slip_min_rise``).
* ``stop_penetration`` / ``stop_contact_time``: deepest excursion of a joint beyond the
  joint limit and the time spent there, from pulse start to the jump's end (apex for a single
  jump); also reported with ``joint_stop: none``, where it is the overshoot nothing stops.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
import math

import numpy as np

from trident_common.pulse import Pulse
from trident_sim.controller import PulseCommand
from trident_sim.dynamics import energy, hanging_theta
from trident_sim.integrator import (
    IDX,
    BatchIntegrator,
    BatchOutcome,
    Context,
    PulseArrays,
    rest_state,
    slips,
)
from trident_sim.params import ParamError, RobotParams
from trident_sim.plant import SimulationError

DEFAULT_RTOL = 1e-8
DEFAULT_ATOL = 1e-10
SETTLE_TIME = 0.25  # [s] simulated past the pulse end before "no lift-off" is declared


@dataclass(frozen=True)
class JumpSummary:
    """Per-jump figures, SI units; times from the start of the pulse's simulation."""

    lifted_off: bool
    liftoff_time: float  # [s], NaN without lift-off
    apex_time: float  # [s], NaN without lift-off
    apex_dy: float  # [m] head rise at the apex (wall +y)
    apex_dx: float  # [m] head lateral displacement at the apex (wall +x, right)
    net_dy: float  # [m] head rise after re-attachment and slip
    work_signed: float  # [J] integral of tau . gamma_dot from pulse start to apex
    work_positive: float  # [J] the same counting only positive joint power
    efficiency: float  # [-] 3 m g apex_dy / work_signed
    specific_resistance: float  # [-] 1 / efficiency
    stop_penetration: float = 0.0  # [rad] deepest joint excursion beyond the joint limit
    stop_contact_time: float = 0.0  # [s] time with a joint beyond the joint limit


@dataclass
class Series:
    """Time series of a simulation (K samples; events appear as repeated times)."""

    t: np.ndarray  # (K,) [s]
    theta: np.ndarray  # (K, 3) [rad]
    theta_dot: np.ndarray  # (K, 3) [rad/s]
    head: np.ndarray  # (K, 2) [m], wall frame
    head_vel: np.ndarray  # (K, 2) [m/s]
    forces: np.ndarray  # (K, 3, 2) [N], F_1 (wall on head), F_2, F_3
    tau: np.ndarray  # (K, 2) [N*m] joint torques
    flight: np.ndarray  # (K,) bool
    work: np.ndarray  # (K, 2) [J] signed and positive-only motor work since the pulse start

    @property
    def gamma(self) -> np.ndarray:
        """Joint angles (K, 2) [rad]."""
        return self.theta[:, 1:] - self.theta[:, :-1]

    @property
    def gamma_dot(self) -> np.ndarray:
        """Joint rates (K, 2) [rad/s]."""
        return self.theta_dot[:, 1:] - self.theta_dot[:, :-1]

    @property
    def power(self) -> np.ndarray:
        """Motor (joint) power tau * gamma_dot (K, 2) [W]."""
        return self.tau * self.gamma_dot

    def energy(self, params: RobotParams) -> np.ndarray:
        """Mechanical energy (K,) [J] of the chain."""
        return energy(params, self.theta, self.theta_dot, self.head, self.head_vel)

    @staticmethod
    def concatenate(parts: Sequence[Series]) -> Series:
        """Join series end to end."""
        return Series(*(np.concatenate([getattr(p, f.name) for p in parts])
                        for f in fields(Series)))


@dataclass
class JumpResult:
    """One simulated pulse: its time series and :class:`JumpSummary` (also as attributes)."""

    series: Series
    summary: JumpSummary
    events: list[tuple[float, str]] = field(default_factory=list)

    def __getattr__(self, name: str) -> object:
        # Series and summary fields read directly: result.apex_dy, result.t, result.gamma.
        if name in ('series', 'summary', 'events'):
            raise AttributeError(name)
        for part in (self.summary, self.series):
            if hasattr(part, name):
                return getattr(part, name)
        raise AttributeError(f'JumpResult has no attribute {name!r}')


@dataclass
class ClimbResult:
    """A sequence of pulses: the joined time series and one summary per pulse."""

    series: Series
    jumps: list[JumpSummary]
    events: list[tuple[float, str]]
    pulse_start: np.ndarray  # (P,) [s] start time of each pulse

    @property
    def net_dy(self) -> float:
        """Total head rise [m] over the climb."""
        return float(sum(j.net_dy for j in self.jumps))

    def __getattr__(self, name: str) -> object:
        if name in ('series', 'jumps', 'events', 'pulse_start'):
            raise AttributeError(name)
        if hasattr(self.series, name):
            return getattr(self.series, name)
        raise AttributeError(f'ClimbResult has no attribute {name!r}')


def _arrays(pulses: Sequence[Pulse]) -> PulseArrays:
    return PulseArrays(np.array([p.gamma_max for p in pulses], float),
                       np.array([p.omega_c for p in pulses], float),
                       np.array([p.omega_e for p in pulses], float),
                       np.array([p.rest_time for p in pulses], float))


def _series(integ: BatchIntegrator, pulse: Pulse, out: BatchOutcome, t0: float = 0.0) -> Series:
    """Build the series of a one-point run; forces and torques in one batched evaluation."""
    tr = out.traces[0]
    t, y, flight = np.array(tr.t), np.array(tr.y), np.array(tr.flight)
    pulses = _arrays([pulse] * len(t))
    ctx = Context(pulses, pulses.breakpoints, np.array(tr.seg), flight)
    forces, tau = integ.forces(t, y, ctx)
    return Series(t + t0, y[:, IDX['theta']], y[:, IDX['theta_dot']], y[:, IDX['head']],
                  y[:, IDX['head_vel']], forces, tau, flight, y[:, IDX['work']])


def summarize(params: RobotParams, out: BatchOutcome, head0: np.ndarray,
              slip: float) -> list[JumpSummary]:
    """Summaries of every point of an 'apex' batch; ``head0`` (N, 2) start positions [m]."""
    result = []
    for k in range(len(out.t)):
        work = out.y[k, IDX['work']]
        stop = {'stop_penetration': float(out.stop_depth[k]),
                'stop_contact_time': float(out.stop_time[k])}
        if math.isnan(out.liftoff_time[k]):
            result.append(JumpSummary(False, math.nan, math.nan, 0.0, 0.0, 0.0, float(work[0]),
                                      float(work[1]), 0.0, math.inf, **stop))
            continue
        if math.isnan(out.apex_time[k]):  # still rising at t_max: no apex figures
            result.append(JumpSummary(True, float(out.liftoff_time[k]), math.nan, math.nan,
                                      math.nan, math.nan, float(work[0]), float(work[1]),
                                      math.nan, math.nan, **stop))
            continue
        ya = out.apex_y[k]
        dy = float(ya[1] - head0[k, 1])
        ws, wp = float(ya[10]), float(ya[11])
        eta = params.total_mass * params.g * dy / ws if ws > 0.0 else math.nan
        charged = slip if slips(dy, params) else 0.0
        result.append(JumpSummary(True, float(out.liftoff_time[k]), float(out.apex_time[k]), dy,
                                  float(ya[0] - head0[k, 0]), dy - charged, ws, wp, eta,
                                  1.0 / eta if eta else math.inf, **stop))
    return result


def _check_tolerance(rtol: float, atol: float) -> None:
    for name, value in (('rtol', rtol), ('atol', atol)):
        if not (math.isfinite(value) and value > 0.0):
            raise ParamError(f'{name} = {value!r}: must be finite and > 0')


def simulate_jump(params: RobotParams, pulse: Pulse, *, drag: bool = True,
                  rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                  t_max: float | None = None, theta0: np.ndarray | None = None
                  ) -> JumpResult:
    """Simulate one pulse from rest (hanging straight by default) to the first apex.

    :param params: robot parameters.
    :param pulse: the commanded pulse (gamma_max may exceed the hardware joint limit).
    :param drag: include the wall's Coulomb drag.
    :param rtol: relative tolerance (scipy meaning). :param atol: absolute tolerance.
    :param t_max: bound on simulated time [s]; default pulse end + 0.25 s.
    :param theta0: starting link angles (3,) [rad].
    :raises ParamError: for a non-physical pulse field or tolerance.
    :raises SimulationError: if the integration fails.
    """
    cmd = PulseCommand(pulse)
    _check_tolerance(rtol, atol)
    bound = cmd.duration + SETTLE_TIME if t_max is None else t_max
    if not (math.isfinite(bound) and bound > 0.0):
        raise ParamError(f't_max = {t_max!r} s: must be finite and > 0')
    integ = BatchIntegrator(params, drag=drag, rtol=rtol, atol=atol)
    y0 = rest_state(1, hanging_theta() if theta0 is None else np.asarray(theta0, float))
    try:
        out = integ.run(_arrays([pulse]), y0, mode='apex', t_max=bound, record=True)
    except FloatingPointError as exc:
        raise SimulationError(str(exc)) from None
    summary = summarize(params, out, y0[:, IDX['head']], params.slip)[0]
    return JumpResult(_series(integ, pulse, out), summary, out.events[0])


def simulate_climb(params: RobotParams, pulses: Sequence[Pulse], *, slip: float | None = None,
                   drag: bool = True, rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL,
                   theta0: np.ndarray | None = None) -> ClimbResult:
    """Simulate pulses one after another; each starts where the previous one settled.

    A pulse ends when its command (including rest) is over and the head holds the wall; if it
    is still in flight then, the next pulse starts at the re-attachment.

    :param slip: slip at every re-attachment [m]; ``params.slip`` if None.
    :raises ParamError: for a non-physical pulse, slip or tolerance.
    :raises SimulationError: if the integration fails or a pulse never re-attaches.
    """
    if not pulses:
        raise ParamError('pulses is empty: give at least one pulse')
    for pulse in pulses:
        PulseCommand(pulse)
    _check_tolerance(rtol, atol)
    if slip is not None:
        if not (math.isfinite(slip) and slip >= 0.0):
            raise ParamError(f'slip = {slip!r} m: must be finite and >= 0')
        params = replace(params, slip=slip)
    integ = BatchIntegrator(params, drag=drag, rtol=rtol, atol=atol)
    y = rest_state(1, hanging_theta() if theta0 is None else np.asarray(theta0, float))
    t0 = 0.0
    parts, jumps, events, starts = [], [], [], []
    for pulse in pulses:
        y[:, IDX['work']] = 0.0
        head0 = y[:, IDX['head']].copy()
        try:
            out = integ.run(_arrays([pulse]), y, mode='climb', record=True)
        except FloatingPointError as exc:
            raise SimulationError(str(exc)) from None
        if out.flight[0]:
            raise SimulationError(f'pulse {pulse.id}: still in flight {SETTLE_TIME} s after '
                                  'its end')
        s = summarize(params, out, head0, params.slip)[0]
        if s.lifted_off:
            s = replace(s, liftoff_time=s.liftoff_time + t0, apex_time=s.apex_time + t0,
                        net_dy=float(out.y[0, 1] - head0[0, 1]))
        jumps.append(s)
        parts.append(_series(integ, pulse, out, t0))
        events.extend((t + t0, kind) for t, kind in out.events[0])
        starts.append(t0)
        t0 += float(out.t[0])
        y = out.y.copy()
    return ClimbResult(Series.concatenate(parts), jumps, events, np.array(starts))
