"""Regime-segment planner: wall-frame goal -> lateral, vertical, lateral segments (pure core).

The robot can only climb, and each regime moves the head by a nearly fixed step per pulse, so a
plan is three straight segments as in the paper's obstacle demonstration: ``n1`` lateral pulses to
a column ``c``, ``nv`` vertical pulses, ``n3`` lateral pulses to the goal. Candidate columns are
the start, the goal and both sides of every obstacle; each candidate is checked against the
obstacles (inflated by a margin, and by the vertical gait's sway on vertical segments) and the
wall bounds, and the cheapest collision-free one wins. Replanning after every jump from the
measured head position closes the loop.
"""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
import math

from trident_gait.displacement import Displacement
from trident_gait.regimes import Regime

Point = tuple[float, float]


class PlanError(ValueError):
    """The goal is infeasible; the message gives the reason."""


@dataclass(frozen=True)
class Rect:
    """Axis-aligned rectangle in the wall plane [m]."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def __post_init__(self) -> None:
        vals = (self.x_min, self.y_min, self.x_max, self.y_max)
        if not all(math.isfinite(v) for v in vals):
            raise PlanError(f'obstacle {vals} has a non-finite corner')
        if self.x_min > self.x_max or self.y_min > self.y_max:
            raise PlanError(f'obstacle {vals}: need x_min <= x_max and y_min <= y_max')

    def inflated(self, margin: float) -> Rect:
        """Return this rectangle grown by ``margin`` on every side."""
        return Rect(self.x_min - margin, self.y_min - margin, self.x_max + margin,
                    self.y_max + margin)

    def contains(self, p: Point) -> bool:
        """Return True when ``p`` is inside or on the border."""
        return self.x_min <= p[0] <= self.x_max and self.y_min <= p[1] <= self.y_max

    def hits_segment(self, p: Point, q: Point) -> bool:
        """Return True when segment p-q touches the rectangle (Liang-Barsky clipping)."""
        t0, t1 = 0.0, 1.0
        dx, dy = q[0] - p[0], q[1] - p[1]
        for den, num in ((-dx, p[0] - self.x_min), (dx, self.x_max - p[0]),
                         (-dy, p[1] - self.y_min), (dy, self.y_max - p[1])):
            if den == 0.0:
                if num < 0.0:
                    return False
                continue
            t = num / den
            if den < 0.0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
            if t0 > t1:
                return False
        return True

    def __str__(self) -> str:
        return (f'[x {self.x_min:.3f}..{self.x_max:.3f}, y {self.y_min:.3f}..{self.y_max:.3f}] '
                'm')


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings (node parameters of the same names)."""

    wall: Rect = Rect(-1.0, -1.0, 1.0, 3.0)  # [m], reachable part of the wall
    tolerance: float = 0.05  # [m], goal radius (one pulse moves the head 4-9 cm)
    max_pulses: int = 200  # pulse budget per goal
    obstacle_margin: float = 0.02  # [m], clearance kept from obstacles by the head
    reversal_penalty: int = 3  # [pulses], cost of reversing the running lateral direction
    # The robot can only climb: no plan may put the head above goal y + tolerance at this many
    # standard deviations of the predicted rise.
    overshoot_sigmas: float = 2.0


_ZERO = Displacement(0.0, 0.0)


@dataclass(frozen=True)
class Stride:
    """Expected displacement of a run's first pulse (after a change of regime) and the rest [m]."""

    first: Displacement
    next: Displacement
    sigma: float = 0.0  # [m], standard deviation of one pulse's rise

    @classmethod
    def same(cls, step: Displacement, sigma: float = 0.0) -> Stride:
        """Return a stride whose first pulse moves like the others."""
        return cls(step, step, sigma)

    def lead(self, continuing: bool) -> Displacement:
        """Return the first pulse's step; ``continuing`` when the regime is already running."""
        return self.next if continuing else self.first

    def run(self, n: int, continuing: bool = False) -> Displacement:
        """Return the displacement of ``n`` pulses."""
        if n <= 0:
            return _ZERO
        lead = self.lead(continuing)
        return Displacement(lead.dx + (n - 1) * self.next.dx, lead.dy + (n - 1) * self.next.dy)


@dataclass(frozen=True)
class Steps:
    """Expected head displacement per pulse of each regime.

    ``vertical`` holds the strides of the next VERTICAL pulse's sign and of the opposite sign
    (the signs alternate).
    """

    left: Stride
    right: Stride
    vertical: tuple[Stride, Stride]

    def vertical_run(self, n: int, continuing: bool = False) -> Displacement:
        """Return the displacement of ``n`` VERTICAL pulses starting with ``vertical[0]``."""
        if n <= 0:
            return _ZERO
        a, b = self.vertical
        lead = a.lead(continuing)
        nb, na = n // 2, (n - 1) // 2  # pulses 1, 3, ... are b; 2, 4, ... are a
        return Displacement(lead.dx + nb * b.next.dx + na * a.next.dx,
                            lead.dy + nb * b.next.dy + na * a.next.dy)

    @property
    def vertical_rise(self) -> float:
        """Return the steady rise per VERTICAL pulse [m]."""
        return 0.5 * (self.vertical[0].next.dy + self.vertical[1].next.dy)

    @property
    def sway(self) -> float:
        """Return the lateral zig-zag amplitude of the vertical gait [m]."""
        return max(abs(d.dx) for st in self.vertical for d in (st.first, st.next))


@dataclass(frozen=True)
class Segment:
    """A run of ``pulses`` pulses of one regime, from ``start`` to the predicted ``end``."""

    regime: Regime
    pulses: int
    start: Point
    end: Point

    @property
    def label(self) -> str:
        """Return e.g. ``'lateral_left x4'``."""
        return f'{self.regime.label} x{self.pulses}'


@dataclass(frozen=True)
class Plan:
    """Segments to run (empty when already there), their predicted end and its goal error."""

    segments: tuple[Segment, ...]
    end: Point
    error: float  # [m], predicted distance from the goal at the end
    candidates: int = field(default=0, compare=False)  # candidate plans evaluated
    overshoot_blocked: int = field(default=0, compare=False)  # candidates that could overshoot

    @property
    def pulses(self) -> int:
        """Return the total pulse count."""
        return sum(s.pulses for s in self.segments)

    @property
    def first(self) -> Segment | None:
        """Return the segment to run now, if any."""
        return self.segments[0] if self.segments else None

    def describe(self) -> str:
        """Return e.g. ``'lateral_left x4 > vertical x20'``."""
        return ' > '.join(s.label for s in self.segments) or 'none'


_LATERALS = {Regime.LATERAL_LEFT, Regime.LATERAL_RIGHT}
EXCESS_WEIGHT = 20.0  # [pulses per tolerance] of predicted error beyond the tolerance
STAY_PENALTY = 2.0  # [pulses], cost of ending outside the tolerance without trying


def _count(distance: float, step: float) -> int:
    """Return the pulse count whose total is nearest ``distance`` (ties round down)."""
    return max(0, math.floor(distance / step + 0.5 - 1e-9))


def _lateral(steps: Steps, dx: float) -> tuple[Regime, Stride] | None:
    """Return the lateral regime moving the head along the sign of ``dx``, if any."""
    for regime, st in ((Regime.LATERAL_LEFT, steps.left), (Regime.LATERAL_RIGHT, steps.right)):
        if (st.first.dx + st.next.dx) * dx > 0.0:
            return regime, st
    return None


def _add(p: Point, d: Displacement) -> Point:
    return p[0] + d.dx, p[1] + d.dy


def _pulses_for(distance: float, stride: Stride, continuing: bool) -> float:
    """Return the (fractional) pulse count whose lateral travel is ``distance`` [m]."""
    lead, step = abs(stride.lead(continuing).dx), abs(stride.next.dx)
    if distance <= lead or step == 0.0:
        return distance / lead if lead else 0.0
    return 1.0 + (distance - lead) / step


def _candidates(start: Point, goal: Point, column: float, clear: bool, steps: Steps,
                current: Regime | None) -> Iterator[list[Segment]]:
    """Yield lateral-to-``column``, vertical, lateral-to-goal plans around the nearest counts.

    The vertical count is tried around its estimate (its parity decides the zig-zag's lateral
    offset) and the last lateral count both rounded down and up, so the best mix of the
    regimes' coarse steps is found. Only a run of the regime already running continues it; any
    other starts with the regime's first-pulse step.
    """
    first: list[Segment] = []
    p = start
    lat1 = _lateral(steps, column - p[0])
    if lat1 is not None:
        reg, stride = lat1
        ratio = _pulses_for(abs(column - p[0]), stride, reg is current)
        # Clearing an obstacle needs the full distance; reaching the goal column the nearest.
        n1 = math.ceil(ratio - 1e-9) if clear else max(0, math.floor(ratio + 0.5 - 1e-9))
        if n1:
            q = _add(p, stride.run(n1, reg is current))
            first.append(Segment(reg, n1, p, q))
            p = q
    before = first[-1].regime if first else current
    v_dy = steps.vertical_rise
    lat_dy = 0.5 * (steps.left.next.dy + steps.right.next.dy)
    lat_dx = 0.5 * (abs(steps.left.next.dx) + abs(steps.right.next.dx))
    # rough count: the last lateral run rises too
    n3_guess = abs(goal[0] - p[0]) / lat_dx if lat_dx else 0.0
    nv_guess = max(0, _count(goal[1] - p[1] - n3_guess * lat_dy, v_dy))
    for nv in range(max(0, nv_guess - 2), nv_guess + 3):
        segments = list(first)
        q = p
        if nv:
            q = _add(p, steps.vertical_run(nv, before is Regime.VERTICAL))
            segments.append(Segment(Regime.VERTICAL, nv, p, q))
        lat3 = _lateral(steps, goal[0] - q[0])
        if lat3 is None:
            yield segments
            continue
        reg3, stride3 = lat3
        cont = reg3 is (segments[-1].regime if segments else current)
        ratio = _pulses_for(abs(goal[0] - q[0]), stride3, cont)
        for n3 in sorted({math.floor(ratio), math.ceil(ratio)}):
            tail = [Segment(reg3, n3, q, _add(q, stride3.run(n3, cont)))] if n3 else []
            yield segments + tail


def _stride_of(steps: Steps, regime: Regime) -> Stride:
    if regime is Regime.LATERAL_LEFT:
        return steps.left
    if regime is Regime.LATERAL_RIGHT:
        return steps.right
    return steps.vertical[0]


def _next_peak(segments: Sequence[Segment], steps: Steps, sigmas: float) -> float:
    """Return the highest head y [m] the plan's next pulse may reach at ``sigmas`` deviations.

    The loop replans after every jump from the measured head, so only the pulse sent now has to
    be bounded: later ones are checked when their turn comes, from where the head really is.
    The bound is applied to vertical pulses, the large rises: one too risky for the goal's
    ceiling leaves the smaller lateral pulses to make the last approach. Those are not held
    back; a head level with the goal but beside it has no other way there.
    """
    seg = segments[0]
    stride = _stride_of(steps, seg.regime)
    dy = (seg.end[1] - seg.start[1]) if seg.pulses == 1 else max(stride.first.dy, stride.next.dy)
    return seg.start[1] + dy + sigmas * stride.sigma


def _plan_peak(segments: Sequence[Segment], steps: Steps, sigmas: float) -> float:
    """Return the highest head y [m] a plan may end at when its next pulse is its last vertical.

    Lateral pulses rise too, and once the last vertical pulse has gone nothing can take back
    what they add: the spread of that pulse and of every lateral one after it adds up
    (independent pulses: variances add). While more vertical pulses follow, a high lateral
    result is absorbed by sending one fewer, so those plans are not bounded here. Bounding
    the last one makes the planner run the uncertain lateral pulses first and leave the last
    vertical approach to be planned from where the head really is.
    """
    vertical = [seg for seg in segments if seg.regime is Regime.VERTICAL]
    if vertical != [segments[0]] or segments[0].pulses != 1:
        return -math.inf
    var = sum(seg.pulses * _stride_of(steps, seg.regime).sigma ** 2 for seg in segments)
    return segments[-1].end[1] + sigmas * math.sqrt(var)


def _collides(segments: Sequence[Segment], plain: Sequence[Rect],
              swayed: Sequence[Rect]) -> bool:
    """Return True when a segment hits an obstacle (pre-inflated; vertical ones by the sway)."""
    for seg in segments:
        for ob in swayed if seg.regime is Regime.VERTICAL else plain:
            if ob.hits_segment(seg.start, seg.end):
                return True
    return False


def check_goal(start: Point, goal: Point, obstacles: Sequence[Rect],
               config: PlannerConfig) -> None:
    """Reject a goal that no plan can reach.

    :raises PlanError: non-finite input, goal beyond the wall bounds, inside an obstacle, or
        below the robot.
    """
    for name, p in (('goal', goal), ('head position', start)):
        if not all(math.isfinite(v) for v in p):
            raise PlanError(f'{name} {p} is not finite')
    if not config.wall.contains(goal):
        raise PlanError(f'goal ({goal[0]:.3f}, {goal[1]:.3f}) m is beyond the wall bounds '
                        f'{config.wall}')
    for i, ob in enumerate(obstacles):
        if ob.inflated(config.obstacle_margin).contains(goal):
            raise PlanError(f'goal ({goal[0]:.3f}, {goal[1]:.3f}) m is inside obstacle {i} {ob} '
                            f'(margin {config.obstacle_margin:.3f} m)')
    if goal[1] < start[1] - config.tolerance:
        raise PlanError(f'goal y {goal[1]:.3f} m is {start[1] - goal[1]:.3f} m below the head '
                        f'(y {start[1]:.3f} m): the robot can only climb')


def plan_path(start: Point, goal: Point, steps: Steps, obstacles: Sequence[Rect] = (),
              config: PlannerConfig = PlannerConfig(), budget: int | None = None,
              current: Regime | None = None) -> Plan:
    """Plan regime segments from ``start`` to ``goal`` (wall frame, [m]).

    :param start: current head position [m]
    :param goal: target head position [m]
    :param steps: expected displacement per pulse of each regime
    :param obstacles: rectangles the head must keep ``config.obstacle_margin`` away from
    :param config: wall bounds, tolerance, margin, default budget
    :param budget: pulses left (``config.max_pulses`` when None)
    :param current: regime running now; a plan continuing it wins ties
    :return: the cheapest collision-free plan; empty when ``start`` is within tolerance
    :raises PlanError: the goal is infeasible (the message says why)
    """
    check_goal(start, goal, obstacles, config)
    budget = config.max_pulses if budget is None else budget
    if math.dist(start, goal) <= config.tolerance:
        return Plan((), start, math.dist(start, goal), 0)
    if steps.vertical_rise <= 0.0:
        raise PlanError('the displacement model gives the vertical regime no rise per pulse')
    margin = config.obstacle_margin
    # Obstacles wholly below the head or above any point a plan can reach cannot be hit.
    v_dy = max(d.dy for st in steps.vertical for d in (st.first, st.next))
    top = max(goal[1], start[1]) + 3.0 * v_dy + config.tolerance
    relevant = [ob for ob in obstacles if ob.y_max >= start[1] - margin - steps.sway
                and ob.y_min <= top + margin + steps.sway]
    plain = [ob.inflated(margin) for ob in relevant]
    swayed = [ob.inflated(margin + steps.sway) for ob in relevant]
    columns = [(goal[0], False), (start[0], False)]
    # Overshooting the goal column and coming back adds left-right pairs: each rises a little
    # with no net lateral motion, a finer vertical step than the vertical gait's.
    lat_dx = 0.5 * (abs(steps.left.next.dx) + abs(steps.right.next.dx))
    columns += [(goal[0] + k * lat_dx, False) for k in (-2, -1, 1, 2)]
    for ob in relevant:
        columns += [(ob.x_min - margin - steps.sway, True), (ob.x_max + margin + steps.sway,
                                                               True)]
    best: tuple[tuple[float, ...], list[Segment]] | None = None
    blocked = 0
    evaluated = 0
    overshoot = 0
    ceiling = goal[1] + config.tolerance
    for column, clear in columns:
        for segments in _candidates(start, goal, column, clear, steps, current):
            evaluated += 1
            end = segments[-1].end if segments else start
            error = math.dist(end, goal)
            first = segments[0].regime if segments else None
            switch = 0.0 if first is current else 1.0
            pulses = sum(s.pulses for s in segments)
            # Replanning every jump must not flip-flop between going round left and right; a
            # last short correction is not a route choice and is not held back.
            reverse = min(config.reversal_penalty, pulses - 1) if {first, current} == _LATERALS \
                else 0
            # One tolerance of error beyond the tolerance weighs as much as EXCESS_WEIGHT pulses:
            # a lexicographic order would trade many pulses for a millimetre.
            excess = max(error - config.tolerance, 0.0) / config.tolerance
            # Staying put outside the tolerance is not free: just outside it, a small excess
            # and no pulse would otherwise beat every plan that gets there.
            stuck = STAY_PENALTY if not segments and excess > 0.0 else 0.0
            cost = (pulses + reverse + EXCESS_WEIGHT * excess + stuck, switch,
                    len(segments), error)
            if best is not None and cost >= best[0]:
                continue  # checking collisions is the expensive part: only for a better plan
            if not all(config.wall.contains(s.end) for s in segments) or \
                    _collides(segments, plain, swayed):
                blocked += 1
                continue
            if segments and segments[0].regime is Regime.VERTICAL and \
                    max(_next_peak(segments, steps, config.overshoot_sigmas),
                        _plan_peak(segments, steps, config.overshoot_sigmas)) > ceiling:
                overshoot += 1  # a climb cannot be undone: never risk ending above the goal
                continue
            best = (cost, segments)
    if best is None and overshoot:
        return Plan((), start, math.dist(start, goal), evaluated, overshoot)
    if best is None:
        raise PlanError(f'no collision-free path inside the wall bounds: all {blocked} candidate '
                        'plans hit an obstacle or leave the wall')
    segments = best[1]
    plan = Plan(tuple(segments), segments[-1].end if segments else start, best[0][-1],
                evaluated, overshoot)
    if plan.pulses > budget:
        raise PlanError(f'unreachable in the pulse budget: needs {plan.pulses} pulses, '
                        f'{budget} left')
    return plan
