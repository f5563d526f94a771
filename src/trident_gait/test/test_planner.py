from __future__ import annotations

import math

import pytest

from trident_gait.displacement import Displacement
from trident_gait.planner import PlanError, PlannerConfig, Rect, Steps, Stride, plan_path
from trident_gait.regimes import Regime

STEPS = Steps(left=Stride.same(Displacement(-0.012, 0.004)),
              right=Stride.same(Displacement(0.012, 0.004)),
              vertical=(Stride.same(Displacement(-0.01, 0.014)),
                        Stride.same(Displacement(0.01, 0.014))))
CONFIG = PlannerConfig(tolerance=0.02, max_pulses=200)


def test_straight_up_is_vertical_only():
    plan = plan_path((0.0, 0.0), (0.0, 0.28), STEPS, config=CONFIG)
    assert [s.regime for s in plan.segments] == [Regime.VERTICAL]
    # 19 pulses already end inside the tolerance: the cheaper plan wins
    assert plan.pulses in (19, 20)
    assert plan.error <= CONFIG.tolerance


def test_up_and_right_uses_lateral_then_vertical_within_tolerance():
    plan = plan_path((0.0, 0.0), (0.1, 0.3), STEPS, config=CONFIG)
    regimes = {s.regime for s in plan.segments}
    assert regimes == {Regime.LATERAL_RIGHT, Regime.VERTICAL}
    assert plan.error <= CONFIG.tolerance
    assert math.dist(plan.end, (0.1, 0.3)) == pytest.approx(plan.error)


def test_obstacle_between_start_and_goal_gives_lateral_vertical_lateral():
    wall = Rect(-0.1, 0.1, 0.1, 0.2)
    plan = plan_path((0.0, 0.0), (0.0, 0.3), STEPS, [wall], CONFIG)
    labels = [s.regime for s in plan.segments]
    assert len(labels) == 3 and labels[1] is Regime.VERTICAL
    assert {labels[0], labels[2]} == {Regime.LATERAL_LEFT, Regime.LATERAL_RIGHT}
    assert plan.error <= CONFIG.tolerance
    margin = CONFIG.obstacle_margin
    for seg in plan.segments:
        grow = margin + (STEPS.sway if seg.regime is Regime.VERTICAL else 0)
        assert not wall.inflated(grow).hits_segment(seg.start, seg.end)


def test_goal_already_within_tolerance_needs_no_pulse():
    plan = plan_path((0.0, 0.0), (0.01, 0.01), STEPS, config=CONFIG)
    assert plan.segments == () and plan.first is None


def test_goal_below_the_robot_is_rejected():
    with pytest.raises(PlanError, match='below the head .*can only climb'):
        plan_path((0.0, 0.5), (0.0, 0.3), STEPS, config=CONFIG)


def test_goal_inside_an_obstacle_is_rejected():
    with pytest.raises(PlanError, match=r'inside obstacle 1 \[x 0\.200\.\.0\.300'):
        plan_path((0.0, 0.0), (0.25, 0.3), STEPS,
                  [Rect(-1, 2, -0.9, 2.1), Rect(0.2, 0.2, 0.3, 0.4)], CONFIG)


def test_goal_beyond_the_wall_bounds_is_rejected():
    config = PlannerConfig(wall=Rect(-0.5, -0.5, 0.5, 1.0))
    with pytest.raises(PlanError, match='beyond the wall bounds'):
        plan_path((0.0, 0.0), (0.0, 1.5), STEPS, config=config)


def test_goal_beyond_the_pulse_budget_is_rejected():
    with pytest.raises(PlanError, match=r'pulse budget: needs 3\d pulses, 10 left'):
        plan_path((0.0, 0.0), (0.0, 0.5), STEPS, config=CONFIG, budget=10)


def test_fully_blocked_goal_is_rejected():
    band = Rect(-2.0, 0.1, 2.0, 0.2)  # spans the whole wall
    with pytest.raises(PlanError, match='no collision-free path'):
        plan_path((0.0, 0.0), (0.0, 0.5), STEPS, [band], CONFIG)


def test_nan_goal_is_rejected():
    with pytest.raises(PlanError, match='goal .* is not finite'):
        plan_path((0.0, 0.0), (math.nan, 0.5), STEPS, config=CONFIG)


def test_bad_obstacle_is_rejected():
    with pytest.raises(PlanError, match='x_min <= x_max'):
        Rect(1.0, 0.0, 0.0, 1.0)


def test_vertical_zigzag_parity_avoids_a_spurious_lateral_correction():
    # after one vertical pulse the head is 1 cm left; the next vertical pulse brings it back
    steps = Steps(STEPS.left, STEPS.right, (STEPS.vertical[1], STEPS.vertical[0]))
    plan = plan_path((-0.01, 0.014), (0.0, 0.28), steps, config=CONFIG,
                     current=Regime.VERTICAL)
    assert [s.regime for s in plan.segments] == [Regime.VERTICAL]


def test_segment_rectangle_intersection():
    r = Rect(0.0, 0.0, 1.0, 1.0)
    assert r.hits_segment((-1.0, 0.5), (2.0, 0.5))
    assert not r.hits_segment((-1.0, 1.5), (2.0, 1.5))
    assert r.hits_segment((-0.5, 0.6), (0.6, -0.5))
    assert not r.hits_segment((-0.5, 0.4), (-0.1, -0.5))


def _near_goal_steps(sigma_v: float) -> Steps:
    """Vertical pulses rise 70 mm (+-10 mm sway), lateral ones 12 mm and move 38 mm."""
    return Steps(left=Stride.same(Displacement(-0.038, 0.012), 0.002),
                 right=Stride.same(Displacement(0.038, 0.012), 0.002),
                 vertical=(Stride.same(Displacement(-0.01, 0.07), sigma_v),
                           Stride.same(Displacement(0.01, 0.07), sigma_v)))


def test_no_pulse_may_climb_past_the_goal_within_the_models_spread():
    """Head 50 mm below the goal, tolerance 30 mm: the ceiling is goal y + 30 mm = 0.13 m.

    A certain 70 mm vertical pulse lands at 0.12 m (inside the tolerance) and is chosen. With a
    10 mm spread its 2-sigma top is 0.12 + 0.02 = 0.14 m > 0.13 m: a climb that cannot be undone,
    so the smaller lateral pulses (12 mm +- 2 mm each, top 0.05 + 0.012 + 0.004) go instead.
    """
    cfg = PlannerConfig(tolerance=0.03, overshoot_sigmas=2.0)
    sure = plan_path((0.0, 0.05), (0.0, 0.10), _near_goal_steps(0.0), config=cfg)
    assert sure.first.regime is Regime.VERTICAL and sure.overshoot_blocked == 0
    risky = plan_path((0.0, 0.05), (0.0, 0.10), _near_goal_steps(0.01), config=cfg)
    assert risky.first.regime in (Regime.LATERAL_LEFT, Regime.LATERAL_RIGHT)
    assert risky.overshoot_blocked > 0
    assert all(s.regime is not Regime.VERTICAL for s in risky.segments)


def test_when_no_pulse_gets_closer_safely_the_plan_is_to_stay():
    """10 mm below the goal, 5 mm tolerance (ceiling 0.105 m): a vertical pulse's top (0.09 +
    0.07 + 2 * 0.01) is far above it, and lateral pulses would end further off (a left-right
    pair rises 24 mm, 14 mm from the goal)."""
    cfg = PlannerConfig(tolerance=0.005, overshoot_sigmas=2.0)
    plan = plan_path((0.0, 0.09), (0.0, 0.10), _near_goal_steps(0.01), config=cfg)
    assert plan.segments == ()
    assert plan.error == pytest.approx(0.01)


def test_a_head_level_with_the_goal_but_beside_it_still_goes_sideways():
    """Head at the goal's height, 0.15 m to its left, a 15 mm spread on the lateral pulses.

    As in the sim, a lateral run rises 12 mm on its first pulse and 2 mm on the next ones: four
    pulses end 18 mm up, inside the tolerance. The first pulse's 2-sigma top (0.10 + 0.012 +
    0.03) passes the 0.13 m ceiling, but the bound holds back vertical pulses only: beside the
    goal there is no other way there.
    """
    lateral = 0.015
    steps = Steps(left=Stride(Displacement(-0.038, 0.012), Displacement(-0.038, 0.002), lateral),
                  right=Stride(Displacement(0.038, 0.012), Displacement(0.038, 0.002), lateral),
                  vertical=_near_goal_steps(0.01).vertical)
    cfg = PlannerConfig(tolerance=0.03, overshoot_sigmas=2.0)
    plan = plan_path((-0.15, 0.10), (0.0, 0.10), steps, config=cfg)
    assert plan.segments and plan.first.regime is Regime.LATERAL_RIGHT
    assert plan.error <= cfg.tolerance


def test_a_vertical_pulse_waits_when_the_lateral_pulses_after_it_could_carry_the_head_past():
    """Goal 90 mm above and 0.15 m right of the head, tolerance 30 mm: the ceiling is +120 mm.

    The vertical gait is running, so "vertical x1 > lateral_right x4" wins ties: it ends at
    +70 + 12 + 3 * 2 = +88 mm, and the vertical pulse's own 2-sigma top is +70 + 2 * 5 = +80 mm.
    With certain lateral pulses it is chosen. If they spread 15 mm each, the plan's 2-sigma top
    is +88 + 2 * sqrt(5^2 + 4 * 15^2) = +148.8 mm, above the ceiling, and nothing could take it
    back after the last vertical pulse: the lateral pulses go first instead.
    """
    def steps(lateral: float) -> Steps:
        return Steps(
            left=Stride(Displacement(-0.038, 0.012), Displacement(-0.038, 0.002), lateral),
            right=Stride(Displacement(0.038, 0.012), Displacement(0.038, 0.002), lateral),
            vertical=_near_goal_steps(0.005).vertical)
    cfg = PlannerConfig(tolerance=0.03, overshoot_sigmas=2.0)
    certain = plan_path((0.0, 0.0), (0.15, 0.09), steps(0.0), config=cfg,
                        current=Regime.VERTICAL)
    assert [s.label for s in certain.segments] == ['vertical x1', 'lateral_right x4']
    assert certain.overshoot_blocked == 0
    spread = plan_path((0.0, 0.0), (0.15, 0.09), steps(0.015), config=cfg,
                       current=Regime.VERTICAL)
    assert [s.label for s in spread.segments] == ['lateral_right x4', 'vertical x1']
    assert spread.overshoot_blocked > 0
    assert spread.end == pytest.approx(certain.end)  # the same place, the safe order
