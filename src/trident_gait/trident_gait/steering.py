"""Closed-loop steering: replan after every jump and pick the next pulse (pure core)."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import math

from trident_common.pulse import Pulse, validate_pulse
from trident_gait.displacement import Displacement, DisplacementModel, pulse_key
from trident_gait.displacement_map import AdaptiveMap, ContextMap, Shape, context_after
from trident_gait.planner import (
    Plan,
    PlanError,
    PlannerConfig,
    Point,
    Rect,
    Steps,
    Stride,
    plan_path,
)
from trident_gait.regimes import GaitSettings, GaitSpec, Regime, active_duration
from trident_gait.shaped import (
    Candidates,
    Lattice,
    LatticeSpec,
    ShapedPlan,
    ShapedStep,
    follow_plan,
    plan_shaped,
)

STEER_REGIMES = (Regime.VERTICAL, Regime.LATERAL_LEFT, Regime.LATERAL_RIGHT)


@dataclass(frozen=True)
class Decision:
    """What to do after a jump: send ``pulse`` under ``regime``, or stop (``pulse`` None)."""

    pulse: Pulse | None
    regime: Regime
    plan: Plan | ShapedPlan | None
    reached: bool = False
    message: str = ''
    step: ShapedStep | None = None  # a shaped pulse's predicted step

    @property
    def finished(self) -> bool:
        """Return True when steering is over."""
        return self.pulse is None


class Gaits:
    """The three steering gaits and the running pulse index of each (VERTICAL alternates)."""

    def __init__(self, gaits: Mapping[Regime, GaitSpec]) -> None:
        missing = [r.label for r in STEER_REGIMES if r not in gaits]
        if missing:
            raise ValueError(f'steering needs gaits for {", ".join(missing)}')
        self.gaits = dict(gaits)
        self.index = {r: 0 for r in gaits}

    def next_pulse(self, regime: Regime, pulse_id: int) -> Pulse:
        """Return the next pulse of ``regime`` and advance its index."""
        pulse = self.gaits[regime].pulse(self.index[regime], pulse_id)
        self.index[regime] += 1
        return pulse

    def steps(self, model: DisplacementModel) -> Steps:
        """Return the per-pulse strides the planner uses, with VERTICAL's sign order."""
        def stride(regime: Regime, ahead: int = 0) -> Stride:
            pulse = self.gaits[regime].pulse(self.index[regime] + ahead)
            first, rest = pulse_key(regime, pulse, False), pulse_key(regime, pulse, True)
            return Stride(model.expected(first), model.expected(rest),
                          max(model.spread(first).dy, model.spread(rest).dy))

        return Steps(left=stride(Regime.LATERAL_LEFT), right=stride(Regime.LATERAL_RIGHT),
                     vertical=(stride(Regime.VERTICAL), stride(Regime.VERTICAL, 1)))


class SteerSession:
    """One steering goal: validates it, then decides each next pulse from the measured head."""

    def __init__(self, goal: Point, start: Point, gaits: Gaits, model: DisplacementModel,
                 obstacles: Sequence[Rect] = (), config: PlannerConfig = PlannerConfig(),
                 max_pulses: int | None = None) -> None:
        """Plan once from ``start``.

        :raises PlanError: the goal is infeasible (below, inside an obstacle, beyond the wall,
            unreachable in the budget).
        """
        self.goal = goal
        self.gaits = gaits
        self.model = model
        self.obstacles = tuple(obstacles)
        self.config = config
        self.max_pulses = config.max_pulses if max_pulses is None else max_pulses
        self.pulses_sent = 0
        self.regime = Regime.STOP
        self.plan = plan_path(start, goal, gaits.steps(model), self.obstacles, config,
                              self.max_pulses)

    def distance(self, position: Point) -> float:
        """Return the distance from ``position`` to the goal [m]."""
        return math.dist(position, self.goal)

    def decide(self, position: Point, pulse_id: int) -> Decision:
        """Replan from the measured ``position`` and return the next pulse or the end."""
        dist = self.distance(position)
        if dist <= self.config.tolerance:
            return self._finish(True, f'{dist:.3f} m from the goal '
                                f'(tolerance {self.config.tolerance:.3f} m)')
        left = self.max_pulses - self.pulses_sent
        if left <= 0:
            return self._finish(False, f'pulse budget of {self.max_pulses} exhausted '
                                f'{dist:.3f} m from the goal')
        try:
            self.plan = plan_path(position, self.goal, self.gaits.steps(self.model),
                                  self.obstacles, self.config, left, self.regime)
        except PlanError as err:
            return self._finish(False, f'{err} ({dist:.3f} m from the goal)')
        segment = self.plan.first
        if segment is None:
            why = (' without risking a climb past the goal (overshoot_sigmas '
                   f'{self.config.overshoot_sigmas:g})' if self.plan.overshoot_blocked else '')
            return self._finish(False, f'cannot get closer{why}: {dist:.3f} m from the goal, '
                                f'tolerance {self.config.tolerance:.3f} m')
        self.regime = segment.regime
        self.pulses_sent += 1
        return Decision(self.gaits.next_pulse(segment.regime, pulse_id), segment.regime,
                        self.plan)

    def _finish(self, reached: bool, message: str) -> Decision:
        self.regime = Regime.STOP
        return Decision(None, Regime.STOP, self.plan, reached, message)


class ShapedSession:
    """One steering goal with shaped pulses: each next pulse from a fresh plan on the map.

    The same interface as :class:`SteerSession`; every pulse is a CUSTOM pulse whose shape the
    shaped planner chose, its rest stretched to the gait's pulse rate, and every measured jump
    adapts the map (:meth:`observe`).
    """

    def __init__(self, goal: Point, start: Point, model: AdaptiveMap | ContextMap,
                 obstacles: Sequence[Rect] = (), config: PlannerConfig = PlannerConfig(),
                 max_pulses: int | None = None, settings: GaitSettings = GaitSettings(),
                 spec: LatticeSpec = LatticeSpec(), last_sign: float | None = None) -> None:
        """Plan once from ``start``.

        :param last_sign: omega_c's sign of the pulse the robot just ran, when it climbs on
            from one (the first pulse is then predicted as the one after it); None from rest

        :raises PlanError: the goal is infeasible, or the tolerance finer than the map lands.
        """
        self.goal = goal
        self.model = model
        self.obstacles = tuple(obstacles)
        self.config = config
        self.settings = settings
        self.max_pulses = config.max_pulses if max_pulses is None else max_pulses
        self.lattice = Lattice(model.base, spec, gamma_limit=settings.limits.gamma_max,
                               omega_limit=settings.limits.omega_max)
        self.pulses_sent = 0
        self.regime = Regime.STOP
        self.shapes: dict[int, ShapedStep] = {}  # pulse id -> the step it was planned as
        self.contexts: dict[int, str | None] = {}  # pulse id -> what it followed
        self.last_sign = last_sign  # omega_c's sign of the last pulse sent
        self.start = start
        self.searches = 0  # full searches; a jump inside its spread keeps the plan
        self.plan = self._search(start, self.max_pulses)

    @property
    def estimated_total(self) -> int:
        """Return the pulses sent plus those the current plan still needs."""
        return self.pulses_sent + (self.plan.pulses if self.plan is not None else 0)

    def distance(self, position: Point) -> float:
        """Return the distance from ``position`` to the goal [m]."""
        return math.dist(position, self.goal)

    def pulse(self, shape: Shape, pulse_id: int) -> Pulse:
        """Return the pulse of ``shape``, resting so that pulses come at the gait's rate."""
        active = active_duration(shape.gamma_max, shape.omega_c, shape.omega_e)
        rest = max(self.settings.rest_time, 1.0 / self.settings.pulse_rate - active)
        return validate_pulse(shape.pulse(min(rest, self.settings.limits.rest_max), pulse_id),
                              self.settings.limits)

    def decide(self, position: Point, pulse_id: int) -> Decision:
        """Replan from the measured ``position`` and return the next pulse or the end."""
        dist = self.distance(position)
        if dist <= self.config.tolerance:
            return self._finish(True, f'{dist:.3f} m from the goal '
                                f'(tolerance {self.config.tolerance:.3f} m)')
        left = self.max_pulses - self.pulses_sent
        if left <= 0:
            return self._finish(False, f'pulse budget of {self.max_pulses} exhausted '
                                f'{dist:.3f} m from the goal')
        try:
            if self.pulses_sent or position != self.start:  # the first plan is from here
                self.plan = self._replan(position, left)
        except PlanError as err:
            return self._finish(False, f'{err} ({dist:.3f} m from the goal)')
        step = self.plan.first
        if step is None:
            return self._finish(True, f'{dist:.3f} m from the goal')
        self.regime = Regime.CUSTOM
        self.pulses_sent += 1
        pulse = self.pulse(step.shape, pulse_id)
        self.shapes[pulse_id] = step
        self.contexts[pulse_id] = context_after(self.last_sign, step.shape)
        self.last_sign = math.copysign(1.0, step.shape.omega_c)
        return Decision(pulse, Regime.CUSTOM, self.plan, step=step)

    def _replan(self, position: Point, left: int) -> ShapedPlan:
        """Follow the plan from ``position`` when the jump kept to it, else search again.

        The next pulse is predicted as the one after the last sent (a :class:`ContextMap`).
        """
        contextual = isinstance(self.model, ContextMap) and self.last_sign is not None
        nxt = self.plan.steps[1].shape if self.plan is not None and self.plan.pulses > 1 \
            else None
        first_model = self.model.for_context(context_after(self.last_sign, nxt)) \
            if contextual and nxt is not None else None
        kept = follow_plan(self.plan, position, self.goal, self.model, self.obstacles,
                           self.config, left, first_model) if self.plan is not None else None
        return kept if kept is not None else self._search(position, left)

    def _search(self, position: Point, left: int) -> ShapedPlan:
        """Search a plan from ``position``, its first pulse predicted after the last sent."""
        contextual = isinstance(self.model, ContextMap) and self.last_sign is not None
        self.searches += 1
        first = Candidates.after(self.lattice, self.model, self.last_sign,
                                 self.config.overshoot_sigmas, self.lattice.spec.merge) \
            if contextual else None
        return plan_shaped(position, self.goal, self.model, self.lattice, self.obstacles,
                           self.config, left, first=first, first_model=(
                               lambda shape: self.model.for_context(
                                   context_after(self.last_sign, shape))) if contextual else None)

    def observe(self, pulse: Pulse, measured: Displacement) -> None:
        """Adapt the map with a measured jump of one of this session's pulses."""
        step = self.shapes.get(pulse.id)
        if step is None or not (math.isfinite(measured.dx) and math.isfinite(measured.dy)):
            return
        if isinstance(self.model, ContextMap):
            self.model.update(step.shape, measured, self.contexts.get(pulse.id))
        else:
            self.model.update(step.shape, measured)

    def _finish(self, reached: bool, message: str) -> Decision:
        self.regime = Regime.STOP
        return Decision(None, Regime.STOP, self.plan, reached, message)
