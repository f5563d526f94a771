from __future__ import annotations

import math

import numpy as np
import pytest

from trident_gait.displacement_map import DisplacementMap
from trident_gait.planner import PlanError, PlannerConfig, Rect
from trident_gait.shaped import Candidates, Lattice, LatticeSpec, follow_plan, plan_shaped

DEG = math.pi / 180.0
G = np.array([30.0, 50.0, 70.0, 90.0]) * DEG
W = np.array([500.0, 1000.0, 1500.0, 2000.0, 2500.0]) * DEG
E = np.array([600.0, 1200.0]) * DEG
# the model's single jumps at 900 deg/s (the gait table), the same at every omega_e
DX = np.array([[-0.021, -0.031, -0.024, -0.013, -0.006],
               [-0.035, -0.055, -0.055, -0.038, -0.024],
               [-0.051, -0.074, -0.076, -0.063, -0.045],
               [-0.065, -0.074, -0.062, -0.076, -0.061]])
DY = np.array([[0.007, 0.009, 0.005, 0.002, 0.0005],
               [0.020, 0.030, 0.023, 0.012, 0.005],
               [0.037, 0.054, 0.045, 0.029, 0.016],
               [0.057, 0.084, 0.086, 0.047, 0.031]])


def model(spread: float = 0.001, omega_e: np.ndarray = E) -> DisplacementMap:
    """The gait table as a map; the spread grows with the rise (a big jump scatters more)."""
    n = omega_e.size
    dx, dy = np.repeat(DX[..., None], n, axis=2), np.repeat(DY[..., None], n, axis=2)
    return DisplacementMap(G, W, omega_e, dx, dy, np.full(dx.shape, spread),
                           spread + 0.05 * dy)


def brute_force(start, goal, cand: Candidates, config, obstacles=(), depth=4):
    """Fewest pulses of the candidates that land with the planner's rules: every sequence.

    Each pulse's swing is checked at 65 points along it (independently of the planner's
    clipping), and no position is merged or pruned.
    """
    tol, s = config.tolerance, config.overshoot_sigmas
    grow = config.obstacle_margin + cand.reach
    t = np.linspace(0.0, 1.0, 65)
    pos = np.asarray([start], float)
    for k in range(1, depth + 1):
        p = np.repeat(pos, len(cand.index), axis=0)
        j = np.tile(np.arange(len(cand.index)), len(pos))
        q = p + cand.step[j]
        ok = q[:, 1] + s * cand.spread[j, 1] <= goal[1] + tol
        path = p[:, None, :] + t[None, :, None] * (q - p)[:, None, :]
        for ob in obstacles:
            g = grow[j][:, None]
            inside = (path[..., 0] >= ob.x_min - g) & (path[..., 0] <= ob.x_max + g) & \
                (path[..., 1] >= ob.y_min - g) & (path[..., 1] <= ob.y_max + g)
            ok &= ~inside.any(axis=1)
        landed = ok & (np.hypot(q[:, 0] - goal[0], q[:, 1] - goal[1]) + cand.reach[j] <= tol)
        if landed.any():
            return k
        pos = q[ok]
    return None


SMALL = LatticeSpec(gamma_step=20 * DEG, omega_step=1000 * DEG, merge=0.0)


@pytest.mark.parametrize('goal, obstacles', [
    ((0.0, 0.15), []), ((-0.12, 0.1), []), ((0.1, 0.2), []),
    ((0.0, 0.2), [Rect(-0.03, 0.05, 0.03, 0.1)]), ((0.1, 0.12), [Rect(0.02, 0.0, 0.2, 0.04)]),
    ((-0.15, 0.17), [Rect(-0.1, 0.0, -0.05, 0.08)])])
def test_planner_matches_the_exhaustive_minimum_on_small_cases(goal, obstacles):
    m = model(omega_e=E[:1])
    lattice = Lattice(m, SMALL)
    config = PlannerConfig(tolerance=0.02, obstacle_margin=0.005)
    cand = Candidates.predict(lattice, m, config.overshoot_sigmas, 0.0)
    best = brute_force((0.0, 0.0), goal, cand, config, obstacles)
    assert best is not None
    plan = plan_shaped((0.0, 0.0), goal, m, lattice, obstacles, config, candidates=cand)
    assert plan.pulses == best
    assert plan.error <= config.tolerance


def test_landing_rule_reshapes_the_last_pulse_onto_the_goal():
    m = model()
    lattice = Lattice(m)
    config = PlannerConfig(tolerance=0.01)
    for goal in ((0.005, 0.2), (-0.163, 0.215), (0.207, 0.303)):
        plan = plan_shaped((0.0, 0.0), goal, m, lattice, config=config)
        last = plan.steps[-1]
        reach = config.overshoot_sigmas * math.hypot(*last.spread)
        # the last pulse lands its spread inside the tolerance, on the goal in expectation
        assert math.dist(last.end, goal) + reach <= config.tolerance
        assert plan.error < 0.002
        # a pulse that lands is not one that travels: it is off the 5 deg x 250 deg/s lattice
        assert plan.pulses <= 5


def test_no_pulse_can_rise_past_the_goal_with_its_own_spread():
    m = model(spread=0.002)  # big jumps scatter up to 6 mm in rise
    config = PlannerConfig(tolerance=0.01)
    goal = (0.0, 0.17)
    plan = plan_shaped((0.0, 0.0), goal, m, Lattice(m), config=config)
    for step in plan.steps:
        assert step.end[1] + config.overshoot_sigmas * step.spread[1] <= goal[1] + 0.01
    # the rule costs pulses against the spread-free optimum (two 86 mm jumps overshoot)
    assert plan.pulses >= 3
    assert plan.error <= config.tolerance


def test_obstacles_are_cleared_by_each_pulse_swing():
    m = model()
    config = PlannerConfig(tolerance=0.01)
    block = Rect(-0.06, 0.12, 0.06, 0.22)
    plan = plan_shaped((0.0, 0.0), (0.0, 0.40), m, Lattice(m), [block], config)
    for step in plan.steps:
        grow = config.obstacle_margin + config.overshoot_sigmas * math.hypot(*step.spread)
        assert not block.inflated(grow).hits_segment(step.start, step.end)
    assert plan.pulses <= 8  # today's three regimes took 21 at 0.05 m
    assert plan.error <= config.tolerance


def test_a_tolerance_finer_than_the_map_is_refused_at_once_with_the_reason():
    m = model(spread=0.004)
    with pytest.raises(PlanError, match='finer than the map can land: its most precise pulse '
                       r'lands within 0\.011 m'):
        plan_shaped((0.0, 0.0), (0.0, 0.3), m, Lattice(m), config=PlannerConfig(tolerance=0.01))


def test_a_goal_below_the_smallest_rise_or_unreachable_is_refused():
    m = model()
    config = PlannerConfig(tolerance=0.01)
    with pytest.raises(PlanError, match='only climb'):
        plan_shaped((0.0, 0.0), (0.0, -0.1), m, Lattice(m), config=config)
    with pytest.raises(PlanError, match='pulse budget'):
        plan_shaped((0.0, 0.0), (0.0, 0.9), m, Lattice(m), config=config, budget=3)


def test_a_jump_inside_its_spread_keeps_the_plan_and_one_outside_is_searched_again():
    m = model()
    config = PlannerConfig(tolerance=0.01)
    block = Rect(-0.06, 0.12, 0.06, 0.22)
    goal = (0.0, 0.40)
    plan = plan_shaped((0.0, 0.0), goal, m, Lattice(m), [block], config)
    assert plan.pulses >= 3
    first = plan.steps[0]
    # landed 0.5 mm off the predicted end, away from the block (inside 2 sigma of a 1 mm
    # spread): the rest is kept; the swing past the block's corner has no room to spare
    near = (first.end[0] - 0.0005, first.end[1])
    kept = follow_plan(plan, near, goal, m, [block], config)
    assert kept is not None
    assert [s.shape for s in kept.steps] == [s.shape for s in plan.steps[1:]]
    assert kept.steps[0].start == near
    for step in kept.steps:  # the same rules as the search: clear swing, never above the goal
        grow = config.obstacle_margin + config.overshoot_sigmas * math.hypot(*step.spread)
        assert not block.inflated(grow).hits_segment(step.start, step.end)
        assert step.end[1] + config.overshoot_sigmas * step.spread[1] <= goal[1] + 0.01
    assert kept.error + config.overshoot_sigmas * math.hypot(*kept.steps[-1].spread) <= 0.01
    assert follow_plan(plan, (first.end[0] + 0.0005, first.end[1]), goal, m, [block],
                       config) is None  # as far off, toward the block: the swing would touch
    # 2 cm off: outside the spread, so the caller searches again
    assert follow_plan(plan, (first.end[0] + 0.02, first.end[1]), goal, m, [block],
                       config) is None
    # inside the spread but the rest would now swing through the block: refused
    assert follow_plan(plan, near, goal, m, [Rect(-0.3, 0.0, 0.3, 0.39)], config) is None
    # a budget smaller than the rest: refused
    assert follow_plan(plan, near, goal, m, [block], config, budget=plan.pulses - 2) is None


def test_the_last_pulse_is_reshaped_to_land_from_where_the_head_is():
    m = model()
    config = PlannerConfig(tolerance=0.01)
    goal = (-0.12, 0.1)
    plan = plan_shaped((0.0, 0.0), goal, m, Lattice(m), config=config)
    assert plan.pulses == 2
    first = plan.steps[0]
    near = (first.end[0] - 0.001, first.end[1] + 0.001)
    kept = follow_plan(plan, near, goal, m, config=config)
    assert kept is not None and kept.pulses == 1
    assert kept.error < 0.002  # reshaped onto the goal from the measured head
