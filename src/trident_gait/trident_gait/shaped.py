"""Shaped-pulse planner: a short sequence of pulses, each shaped from the displacement map.

Every pulse's (gamma_max, signed omega_c, omega_e) is chosen from a lattice over the map's pulse
limits, not from three fixed regimes. The plan is the fewest pulses found by a beam-limited
breadth-first search over the head positions they reach (one layer per pulse, positions merged
per cell, ranked by an obstacle-free lower bound on the pulses still needed). A step is allowed
when

- its swing (the segment from start to end, grown by the obstacle margin and by the pulse's own
  ``overshoot_sigmas`` spread) stays clear of every obstacle and inside the wall, and
- it never rises past the goal: end y plus ``overshoot_sigmas`` of its own rise's spread stays
  below goal y + tolerance (the robot can only climb).

The landing rule: a plan ends with a pulse whose predicted end, grown by its spread, lies inside
the tolerance; the last pulse is then shaped continuously (a least-squares solve on the map) to
land on the goal. A tolerance finer than the most precise pulse of the map is refused at once.
The loop sends only the first pulse and looks again at the measured head after every jump. A
head that landed inside its pulse's spread keeps the rest of its plan (:func:`follow_plan`:
the steps re-predicted from where it is, checked against the same rules); only a jump that
leaves its spread, or a plan the check refuses, is searched again.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import math
import time

import numpy as np
from scipy.optimize import least_squares

from trident_gait.displacement_map import (
    AFTER_REVERSAL,
    AFTER_SAME,
    AdaptiveMap,
    ContextMap,
    DisplacementMap,
    Shape,
)
from trident_gait.planner import PlanError, PlannerConfig, Point, Rect, check_goal

DEG = math.pi / 180.0
HEURISTIC_DIRECTIONS = 12  # directions of the support-function lower bound (upper half plane)
JAC_STEP = np.array([1e-4, 1e-3])  # [rad, rad/s], the landing solve's difference steps
SORT_SPAN = 1 << 23  # [um], distances to the goal this far apart still order within a cell


@dataclass(frozen=True)
class LatticeSpec:
    """Candidate pulse shapes: steps over the map's gamma_max and |omega_c| ranges."""

    gamma_step: float = 5.0 * DEG  # [rad]
    omega_step: float = 250.0 * DEG  # [rad/s]
    merge: float = 0.002  # [m], candidates whose steps are closer than this count as one
    beam: int = 150  # head positions kept per pulse layer
    cell: float = 0.004  # [m], positions closer than this are merged


@dataclass(frozen=True)
class ShapedStep:
    """One planned pulse: its shape, predicted start and end [m] and spread [m]."""

    shape: Shape
    start: Point
    end: Point
    spread: tuple[float, float]  # (dx_std, dy_std) [m]

    @property
    def step(self) -> tuple[float, float]:
        """Return the predicted (dx, dy) [m]."""
        return self.end[0] - self.start[0], self.end[1] - self.start[1]

    @property
    def label(self) -> str:
        """Return e.g. ``'62.5 deg, +1500 deg/s, e 900 deg/s'``."""
        return self.shape.describe()


@dataclass(frozen=True)
class ShapedPlan:
    """Pulses to send (empty when already there), their predicted end and its goal error."""

    steps: tuple[ShapedStep, ...]
    end: Point
    error: float  # [m]
    expanded: int = field(default=0, compare=False)  # positions expanded by the search
    seconds: float = field(default=0.0, compare=False)  # planning time
    # [m], a last pulse ending this near the goal lands once reshaped (the landing rule)
    capture: float = field(default=0.0, compare=False)

    @property
    def pulses(self) -> int:
        """Return the pulse count."""
        return len(self.steps)

    @property
    def first(self) -> ShapedStep | None:
        """Return the pulse to send now, if any."""
        return self.steps[0] if self.steps else None

    @property
    def segments(self) -> tuple[ShapedStep, ...]:
        """Return the steps (a plan's waypoints and labels, as the regime planner's segments)."""
        return self.steps

    def describe(self) -> str:
        """Return e.g. ``'5 shaped pulses'``, the plan in one phrase."""
        if not self.steps:
            return 'none'
        return f'{self.pulses} shaped pulse{"s" if self.pulses != 1 else ""}'


class Lattice:
    """Candidate shapes over a map's limits (both signs of omega_c, every omega_e of the map)."""

    def __init__(self, base: DisplacementMap, spec: LatticeSpec = LatticeSpec(),
                 gamma_limit: float = math.inf, omega_limit: float = math.inf) -> None:
        b = base.bounds
        g_hi = min(b['gamma_max'][1], gamma_limit)
        w_hi = min(b['omega_c'][1], omega_limit)
        gammas = _steps(b['gamma_max'][0], g_hi, spec.gamma_step)
        omegas = _steps(b['omega_c'][0], w_hi, spec.omega_step)
        g, w, e = np.meshgrid(gammas, np.concatenate([omegas, -omegas]), base.omega_e,
                              indexing='ij')
        self.gamma_max, self.omega_c, self.omega_e = g.ravel(), w.ravel(), e.ravel()
        self.spec = spec

    def __len__(self) -> int:
        return self.gamma_max.size

    def shape(self, i: int) -> Shape:
        """Return candidate ``i``."""
        return Shape(float(self.gamma_max[i]), float(self.omega_c[i]), float(self.omega_e[i]))


def _steps(lo: float, hi: float, step: float) -> np.ndarray:
    n = max(1, int(math.floor((hi - lo) / step + 1e-9)) + 1)
    out = lo + step * np.arange(n)
    return out if out[-1] >= hi - 1e-9 else np.append(out, hi)


@dataclass(frozen=True)
class Candidates:
    """The lattice's predicted steps: indices into the lattice, (dx, dy), spread, reach."""

    index: np.ndarray  # (m,)
    step: np.ndarray  # (m, 2) [m]
    spread: np.ndarray  # (m, 2) [m]
    reach: np.ndarray  # (m,) [m], sigmas * |spread|: how far the end may land off

    @classmethod
    def predict(cls, lattice: Lattice, model: AdaptiveMap | DisplacementMap, sigmas: float,
                merge: float) -> Candidates:
        """Predict every candidate and keep, per ``merge`` cell of step, the most precise."""
        rows = model.predict_arrays(lattice.gamma_max, lattice.omega_c, lattice.omega_e)
        return cls.from_rows(rows, sigmas, merge)

    @classmethod
    def after(cls, lattice: Lattice, model: ContextMap, last_sign: float, sigmas: float,
              merge: float) -> Candidates:
        """Predict every candidate as the pulse after one whose omega_c had ``last_sign``."""
        args = (lattice.gamma_max, lattice.omega_c, lattice.omega_e)
        same = model.for_context(AFTER_SAME).predict_arrays(*args)
        other = model.for_context(AFTER_REVERSAL).predict_arrays(*args)
        rows = np.where((np.sign(lattice.omega_c) == last_sign)[:, None], same, other)
        return cls.from_rows(rows, sigmas, merge)

    @classmethod
    def from_rows(cls, rows: np.ndarray, sigmas: float, merge: float) -> Candidates:
        """Keep, of predicted (dx, dy, dx_std, dy_std) rows, the most precise per cell."""
        step, spread = rows[:, :2], np.abs(rows[:, 2:])
        reach = sigmas * np.hypot(spread[:, 0], spread[:, 1])
        rising = step[:, 1] > 1e-4  # a pulse that does not lift off goes nowhere
        idx = np.flatnonzero(rising)
        if merge > 0.0 and idx.size:
            key = np.floor(step[idx] / merge).astype(np.int64)
            order = np.lexsort((reach[idx], key[:, 1], key[:, 0]))
            _, first = np.unique(key[order], axis=0, return_index=True)
            idx = idx[order[first]]
        return cls(idx, step[idx], spread[idx], reach[idx])


def support_bound(vectors: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Return a lower bound on the pulses whose steps sum to each of ``vectors`` (n, 2).

    Along a direction u, one pulse advances at most max(u . step); the sum of k pulses at most k
    times that (support functions add over Minkowski sums), so ``u . v / max(u . step)`` pulses
    are needed, for every u. Obstacles only add pulses.
    """
    ang = np.linspace(0.0, math.pi, HEURISTIC_DIRECTIONS + 1)
    ang = np.concatenate([ang, [-0.25 * math.pi, -0.75 * math.pi, -0.5 * math.pi]])
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    reach = (steps @ u.T).max(axis=0)  # (K,)
    along = vectors @ u.T  # (n, K)
    with np.errstate(divide='ignore', invalid='ignore'):
        need = np.where(along > 0.0, np.where(reach > 0.0, along / reach, np.inf), 0.0)
    return need.max(axis=1)


def _segment_hits(p: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Return where segments p->q touch boxes [lo, hi] (Liang-Barsky, broadcast arrays)."""
    d = q - p
    t0 = np.zeros(np.broadcast_shapes(p.shape, q.shape, lo.shape)[:-1])
    t1 = np.ones_like(t0)
    ok = np.ones(t0.shape, bool)
    with np.errstate(divide='ignore', invalid='ignore'):
        for a in (0, 1):
            da, pa = d[..., a], p[..., a]
            flat = da == 0.0
            ta, tb = (lo[..., a] - pa) / da, (hi[..., a] - pa) / da
            t0 = np.maximum(t0, np.where(flat, 0.0, np.minimum(ta, tb)))
            t1 = np.minimum(t1, np.where(flat, 1.0, np.maximum(ta, tb)))
            ok &= ~flat | ((lo[..., a] <= pa) & (pa <= hi[..., a]))
    return ok & (t0 <= t1)


def check_tolerance(candidates: Candidates, tolerance: float, sigmas: float) -> None:
    """Refuse a tolerance the map cannot land in: no pulse lands that precisely.

    :raises PlanError: every pulse's ``sigmas`` spread is wider than the tolerance.
    """
    if candidates.index.size == 0:
        raise PlanError('the displacement map has no pulse that rises')
    best = int(np.argmin(candidates.reach))
    if candidates.reach[best] > tolerance:
        raise PlanError(
            f'tolerance {tolerance:.3f} m is finer than the map can land: its most precise '
            f'pulse lands within {candidates.reach[best]:.3f} m ({sigmas:g} sigma of its '
            f'spread, dx_std {candidates.spread[best, 0] * 1000:.1f} mm, dy_std '
            f'{candidates.spread[best, 1] * 1000:.1f} mm)')


def plan_shaped(start: Point, goal: Point, model: AdaptiveMap | DisplacementMap,
                lattice: Lattice, obstacles: Sequence[Rect] = (),
                config: PlannerConfig = PlannerConfig(), budget: int | None = None,
                candidates: Candidates | None = None, first: Candidates | None = None,
                first_model: Callable[[Shape], AdaptiveMap | DisplacementMap] | None = None
                ) -> ShapedPlan:
    """Plan the fewest shaped pulses from ``start`` to ``goal`` (wall frame, [m]).

    :param model: the (adapted) displacement map the pulses are predicted from
    :param lattice: candidate shapes
    :param obstacles: rectangles the head's swing keeps ``config.obstacle_margin`` away from
    :param config: wall bounds, tolerance, margin, overshoot_sigmas, default budget
    :param budget: pulses left (``config.max_pulses`` when None)
    :param candidates: the lattice's predictions, when the caller has them
    :param first: the predictions for the first pulse, when they differ (the pulse after the
        last one sent: :meth:`Candidates.after`); the later ones come from ``candidates``
    :param first_model: the map ``first`` predicted a shape from (a one-pulse plan lands on it)
    :return: the plan; empty when ``start`` is within tolerance
    :raises PlanError: the goal is infeasible (the message says why)
    """
    began = time.perf_counter()
    check_goal(start, goal, obstacles, config)
    budget = config.max_pulses if budget is None else budget
    tol, sigmas = config.tolerance, config.overshoot_sigmas
    if math.dist(start, goal) <= tol:
        return ShapedPlan((), start, math.dist(start, goal))
    spec = lattice.spec
    cand = candidates or Candidates.predict(lattice, model, sigmas, spec.merge)
    check_tolerance(cand, tol, sigmas)
    if start[1] + float(cand.step[:, 1].min()) > goal[1] + tol:
        raise PlanError(f'the goal is {goal[1] - start[1]:.3f} m above the head, less than the '
                        f'smallest rise {cand.step[:, 1].min():.3f} m of any pulse')
    g = np.asarray(goal, float)
    ceiling = goal[1] + tol
    w = config.wall
    # the last pulse is reshaped continuously: a lattice end this close to a landing counts
    capture = max(tol - cand.reach.min(), 0.0)
    first = first or cand
    layer_of = {id(c): _Layer(c, config, obstacles) for c in (first, cand)}
    positions = np.asarray([start], float)
    layers: list[tuple[np.ndarray, np.ndarray]] = []  # (parent, candidate) per kept position
    expanded = 0
    over_budget = True  # the loop ran out of pulses (not out of positions)
    for k in range(1, budget + 1):
        c = first if k == 1 else cand
        layer = layer_of[id(c)]
        p = positions[:, None, :]
        q = p + c.step[None, :, :]  # (n, m, 2)
        expanded += positions.shape[0]
        ok = (q[..., 1] + sigmas * c.spread[None, :, 1] <= ceiling)
        ok &= (q[..., 0] >= w.x_min) & (q[..., 0] <= w.x_max) & (q[..., 1] >= w.y_min) & \
            (q[..., 1] <= w.y_max)
        for lo, hi in layer.boxes:
            ok &= ~_segment_hits(p, q, lo[None], hi[None])
        err = np.hypot(q[..., 0] - g[0], q[..., 1] - g[1])
        land = ok & layer.can_land[None, :] & (err <= np.maximum(layer.land_radius[None, :],
                                                                  capture))
        if land.any():
            score = np.where(land, err / np.maximum(layer.land_radius[None, :], 1e-9), np.inf)
            i, j = np.unravel_index(int(np.argmin(score)), score.shape)
            steps = _reconstruct(layers, first, cand, lattice, start, int(i), int(j))
            steps = _land(steps, goal, first_model(steps[0].shape) if k == 1 and
                          first_model is not None else model, config, obstacles)
            end = steps[-1].end
            return ShapedPlan(tuple(steps), end, math.dist(end, goal), expanded,
                              time.perf_counter() - began, capture)
        ii, jj = np.nonzero(ok)
        if ii.size == 0:
            over_budget = False
            break
        qq = q[ii, jj]
        # one position per cell (the one nearest the goal), then the best by the lower bound
        dist = np.hypot(qq[:, 0] - g[0], qq[:, 1] - g[1])
        cells = np.floor(qq / spec.cell).astype(np.int64)
        key = cells[:, 0] * 1_000_003 + cells[:, 1]
        # one sort of one int64 key (cell, then distance in um) instead of a lexsort of two:
        # this sort is most of a plan's time
        order = np.argsort(key * SORT_SPAN + np.minimum(dist * 1e6, SORT_SPAN - 1).astype(
            np.int64))
        new_cell = np.ones(order.size, bool)
        new_cell[1:] = key[order][1:] != key[order][:-1]
        chosen = order[new_cell]
        h = support_bound(g[None, :] - qq[chosen], cand.step)
        if not np.isfinite(h).any():
            over_budget = False  # every position is past the goal's reach, not the budget's
            break
        h = np.maximum(h - tol / max(float(np.abs(cand.step).max()), 1e-9), 0.0)
        keep = k + np.ceil(h - 1e-9) <= budget
        chosen, h = chosen[keep], h[keep]
        if chosen.size == 0:
            over_budget = True
            break
        chosen = chosen[np.lexsort((dist[chosen], h))][:spec.beam]
        layers.append((ii[chosen], jj[chosen]))
        positions = qq[chosen]
    if over_budget:
        raise PlanError(f'unreachable in the pulse budget: no landing within {budget} pulses')
    if goal[1] < start[1] + float(cand.step[:, 1].min()) - tol:
        raise PlanError(f'no pulse rises less than {cand.step[:, 1].min() * 1000:.1f} mm: the '
                        f'goal is {(goal[1] - start[1]) * 1000:+.1f} mm from the head in y')
    raise PlanError('no collision-free path inside the wall bounds that lands within the '
                    f'tolerance {tol:.3f} m without climbing past the goal')


@dataclass
class _Layer:
    """What a search layer derives from its candidates: the obstacles grown, landing radii."""

    boxes: list[tuple[np.ndarray, np.ndarray]]
    land_radius: np.ndarray  # (m,) [m]
    can_land: np.ndarray  # (m,) bool: its spread fits inside the tolerance

    def __init__(self, cand: Candidates, config: PlannerConfig, obstacles: Sequence[Rect]
                 ) -> None:
        grow = config.obstacle_margin + cand.reach  # (m,) swing: margin plus its own spread
        self.boxes = [(np.stack([ob.x_min - grow, ob.y_min - grow], axis=1),
                       np.stack([ob.x_max + grow, ob.y_max + grow], axis=1))
                      for ob in obstacles]
        self.land_radius = np.maximum(config.tolerance - cand.reach, 0.0)
        # a pulse whose own spread is wider than the tolerance may not be the last, however
        # near the goal it ends: it would land off as often as not, above the goal for all it
        # knows, and the robot cannot come down
        self.can_land = cand.reach <= config.tolerance


def _reconstruct(layers: list[tuple[np.ndarray, np.ndarray]], first: Candidates,
                 cand: Candidates, lattice: Lattice, start: Point, i: int, j: int
                 ) -> list[ShapedStep]:
    """Return the pulses from ``start`` to the landing step (j) from position ``i``."""
    chain = [j]
    for parents, choices in reversed(layers):
        chain.append(int(choices[i]))
        i = int(parents[i])
    chain.reverse()
    steps, p = [], start
    for k, n in enumerate(chain):
        c = first if k == 0 else cand
        q = (p[0] + float(c.step[n, 0]), p[1] + float(c.step[n, 1]))
        steps.append(ShapedStep(lattice.shape(int(c.index[n])), p, q,
                                (float(c.spread[n, 0]), float(c.spread[n, 1]))))
        p = q
    return steps


def _land(steps: list[ShapedStep], goal: Point, model: AdaptiveMap | DisplacementMap,
          config: PlannerConfig, obstacles: Sequence[Rect]) -> list[ShapedStep]:
    """Reshape the last pulse continuously so that it lands on the goal (the landing rule).

    The lattice's pulse is the start of a least-squares solve over gamma_max and |omega_c| on
    the map; the solved shape replaces it when it lands nearer with its spread inside the
    tolerance and still does not climb past the goal.
    """
    last = steps[-1]
    base = getattr(model, 'base', model)  # an adapted map's bounds are its base map's
    b = base.bounds
    sign = 1.0 if last.shape.omega_c > 0 else -1.0
    e = last.shape.omega_e
    target = np.array([goal[0] - last.start[0], goal[1] - last.start[1]])

    def residual(x: np.ndarray) -> np.ndarray:
        row = model.predict_arrays(x[0], sign * x[1], e)[0]
        return (row[:2] - target) * 1000.0  # [mm]: well scaled for the solver

    def jacobian(x: np.ndarray) -> np.ndarray:
        # both forward differences in one prediction (the map is piecewise linear); a step
        # that would leave the bounds is taken backward
        h = np.where(x + JAC_STEP <= hi, JAC_STEP, -JAC_STEP)
        rows = model.predict_arrays(np.array([x[0], x[0] + h[0], x[0]]),
                                    sign * np.array([x[1], x[1], x[1] + h[1]]), e)
        return (rows[1:, :2] - rows[0, :2]).T * 1000.0 / h

    x0 = np.array([last.shape.gamma_max, abs(last.shape.omega_c)])
    lo = np.array([b['gamma_max'][0], b['omega_c'][0]])
    hi = np.array([max(b['gamma_max'][1], lo[0] + 1e-9), max(b['omega_c'][1], lo[1] + 1e-9)])
    try:
        sol = least_squares(residual, np.clip(x0, lo, hi), jac=jacobian, bounds=(lo, hi),
                            x_scale=np.array([0.1, 5.0]), max_nfev=12)
    except ValueError:
        return steps
    shape = Shape(float(sol.x[0]), float(sign * sol.x[1]), e)
    pred = model.predict(shape)
    end = (last.start[0] + pred.mean.dx, last.start[1] + pred.mean.dy)
    sigmas = config.overshoot_sigmas
    reach = sigmas * math.hypot(pred.spread.dx, pred.spread.dy)
    err = math.dist(end, goal)
    old = math.dist(last.end, goal)
    grow = config.obstacle_margin + reach
    clear = not any(ob.inflated(grow).hits_segment(last.start, end) for ob in obstacles)
    if clear and err < old and err + reach <= max(config.tolerance, old + sigmas * math.hypot(
            *last.spread)) and end[1] + sigmas * pred.spread.dy <= goal[1] + config.tolerance:
        steps[-1] = ShapedStep(shape, last.start, end, (pred.spread.dx, pred.spread.dy))
    return steps


def follow_plan(plan: ShapedPlan, position: Point, goal: Point,
                model: AdaptiveMap | DisplacementMap, obstacles: Sequence[Rect] = (),
                config: PlannerConfig = PlannerConfig(), budget: int | None = None,
                first_model: AdaptiveMap | DisplacementMap | None = None
                ) -> ShapedPlan | None:
    """Return the rest of ``plan`` after its first pulse, from the measured ``position``.

    The search is the costly part of planning and a jump that lands where it was predicted
    changes nothing it decided, so the remaining shapes are kept: re-predicted on the (adapted)
    ``model`` from ``position`` and held to the search's rules (swing clear of the obstacles
    and inside the wall, never above the goal, the last pulse landing within the tolerance;
    the pulse about to be sent last is reshaped to land, as the search does).

    :param first_model: the map of the next pulse, when it differs (the pulse after the one
        just sent, :meth:`ContextMap.for_context`); the later ones come from ``model``
    :return: the plan to follow, or None when the head left the first pulse's spread or the
        rest breaks a rule (the caller searches again)
    """
    budget = config.max_pulses if budget is None else budget
    sigmas, tol = config.overshoot_sigmas, config.tolerance
    if plan.pulses < 2 or plan.pulses - 1 > budget:
        return None
    sent = plan.steps[0]
    if math.dist(position, sent.end) > sigmas * math.hypot(*sent.spread):
        return None
    rest = plan.steps[1:]
    rows = model.predict_arrays(np.array([s.shape.gamma_max for s in rest]),
                                np.array([s.shape.omega_c for s in rest]),
                                np.array([s.shape.omega_e for s in rest]))
    next_model = first_model or model
    if first_model is not None:
        nxt = rest[0].shape
        rows[0] = first_model.predict_arrays(nxt.gamma_max, nxt.omega_c, nxt.omega_e)[0]
    steps, p, w = [], position, config.wall
    for old, (dx, dy, sx, sy) in zip(rest, rows, strict=True):
        q = (p[0] + float(dx), p[1] + float(dy))
        step = ShapedStep(old.shape, p, q, (abs(float(sx)), abs(float(sy))))
        grow = config.obstacle_margin + sigmas * math.hypot(*step.spread)
        if q[1] + sigmas * step.spread[1] > goal[1] + tol or not w.contains(q) or \
                any(ob.inflated(grow).hits_segment(p, q) for ob in obstacles):
            return None
        steps.append(step)
        p = q
    # the search's landing rule: inside the tolerance with its spread, or near enough that
    # reshaping the last pulse (when it is the one sent) lands it
    reach = sigmas * math.hypot(*steps[-1].spread)
    if reach > tol or math.dist(p, goal) > max(tol - reach, plan.capture):
        return None
    if len(steps) == 1:
        steps = _land(steps, goal, next_model, config, obstacles)
    end = steps[-1].end
    return ShapedPlan(tuple(steps), end, math.dist(end, goal), capture=plan.capture)
