from __future__ import annotations

import math

import numpy as np
import pytest

from trident_gait.displacement import (
    Displacement,
    DisplacementModel,
    default_table_path,
    load_table,
    pulse_key,
)
from trident_gait.planner import PlanError, PlannerConfig, Rect
from trident_gait.regimes import Regime, make_gait
from trident_gait.steering import Gaits, SteerSession

CONFIG = PlannerConfig(tolerance=0.03, max_pulses=150)


def setup(start=(0.0, 0.0)):
    specs = {r: make_gait(r) for r in (Regime.VERTICAL, Regime.LATERAL_LEFT,
                                       Regime.LATERAL_RIGHT)}
    table = load_table(default_table_path())
    return Gaits(specs), DisplacementModel(table, specs), table


def run(session, model, gaits, start, truth, obstacles=(), rng=None, limit=300):
    """Drive the session with a 'true robot' whose jumps are truth(pulse) + noise."""
    rng = rng or np.random.default_rng(0)
    pos = start
    path = [pos]
    regimes = []
    for i in range(limit):
        decision = session.decide(pos, i)
        if decision.finished:
            return decision, path, regimes
        d = truth(decision.pulse)
        step = Displacement(d.dx + rng.normal(0, 5e-4), d.dy + rng.normal(0, 5e-4))
        model.update(pulse_key(decision.regime, decision.pulse), step)
        pos = (pos[0] + step.dx, pos[1] + step.dy)
        path.append(pos)
        regimes.append(decision.regime)
    raise AssertionError('session never finished')


def test_closed_loop_reaches_goal_with_a_robot_weaker_than_the_model():
    gaits, model, table = setup()
    def truth(p):  # the real robot climbs 30 % less and slips 2 mm per jump
        d = table.lookup(p.gamma_max, p.omega_c)
        return Displacement(0.8 * d.dx, 0.7 * d.dy - 0.002)
    goal = (0.1, 0.3)
    session = SteerSession(goal, (0.0, 0.0), gaits, model, config=CONFIG)
    decision, path, regimes = run(session, model, gaits, (0.0, 0.0), truth)
    assert decision.reached, decision.message
    assert math.dist(path[-1], goal) <= CONFIG.tolerance
    # the model moved its lateral estimate towards the weaker robot (lateral ran most)
    seed = table.lookup(50 * math.pi / 180, 2000 * math.pi / 180)
    used = {r for r in regimes}
    for regime in used:
        est = model.per_pulse(regime)
        prior_dy = seed.dy if regime is not Regime.VERTICAL else \
            table.lookup(math.pi / 2, 1000 * math.pi / 180).dy
        truth_dy = 0.7 * prior_dy - 0.002
        assert est.dy < prior_dy - 0.25 * (prior_dy - truth_dy), regime


def test_closed_loop_steers_around_an_obstacle_lateral_vertical_lateral():
    gaits, model, table = setup()
    obstacle = Rect(-0.06, 0.08, 0.06, 0.2)
    goal = (0.0, 0.3)
    session = SteerSession(goal, (0.0, 0.0), gaits, model, [obstacle], CONFIG)
    first = [s.regime for s in session.plan.segments]
    assert len(first) == 3 and first[1] is Regime.VERTICAL
    decision, path, regimes = run(session, model, gaits, (0.0, 0.0),
                                  lambda p: table.lookup(p.gamma_max, p.omega_c), [obstacle])
    assert decision.reached, decision.message
    assert not any(obstacle.contains(p) for p in path)
    assert regimes[0] in (Regime.LATERAL_LEFT, Regime.LATERAL_RIGHT)


def test_infeasible_goal_is_rejected_at_start():
    gaits, model, _ = setup()
    with pytest.raises(PlanError, match='inside obstacle'):
        SteerSession((0.0, 0.3), (0.0, 0.0), gaits, model, [Rect(-0.1, 0.25, 0.1, 0.35)],
                     CONFIG)
    with pytest.raises(PlanError, match='can only climb'):
        SteerSession((0.0, -0.3), (0.0, 0.0), gaits, model, config=CONFIG)


def test_budget_exhaustion_stops_without_reaching():
    gaits, model, table = setup()
    session = SteerSession((0.0, 0.3), (0.0, 0.0), gaits, model, config=CONFIG)
    # a robot that barely climbs: the budget runs out
    decision, path, _ = run(session, model, gaits, (0.0, 0.0),
                            lambda p: Displacement(0.0, 0.0005))
    assert not decision.reached
    assert 'budget' in decision.message


def test_overshoot_above_goal_finishes_with_the_reason():
    gaits, model, _ = setup()
    session = SteerSession((0.0, 0.3), (0.0, 0.0), gaits, model, config=CONFIG)
    decision = session.decide((0.0, 0.5), 0)
    assert decision.finished and not decision.reached
    assert 'can only climb' in decision.message


def test_vertical_pulses_alternate_sign_across_replans():
    gaits, model, table = setup()
    # Eight vertical pulses: an odd count would end one pulse's lateral swing off the goal.
    rise = table.lookup(90 * math.pi / 180, 1000 * math.pi / 180).dy
    session = SteerSession((0.0, 8 * rise), (0.0, 0.0), gaits, model, config=CONFIG)
    pos, signs = (0.0, 0.0), []
    for i in range(20):
        decision = session.decide(pos, i)
        if decision.finished:
            break
        assert decision.regime is Regime.VERTICAL
        signs.append(math.copysign(1, decision.pulse.omega_c))
        d = table.lookup(decision.pulse.gamma_max, decision.pulse.omega_c)
        pos = (pos[0] + d.dx, pos[1] + d.dy)
    assert decision.reached, decision.message
    assert len(signs) >= 6
    assert all(a == -b for a, b in zip(signs, signs[1:], strict=False))


def test_shaped_session_lands_within_a_centimetre_on_a_robot_weaker_than_the_map():
    from trident_gait.displacement_map import AdaptiveMap, default_map_path, load_map
    from trident_gait.regimes import pulse_duration
    from trident_gait.steering import ShapedSession

    base = load_map(default_map_path())
    model = AdaptiveMap(base)
    config = PlannerConfig(tolerance=0.01, max_pulses=30)
    goal = (0.05, 0.30)
    session = ShapedSession(goal, (0.0, 0.0), model, [Rect(-0.05, 0.1, 0.05, 0.15)], config)
    first_total = session.estimated_total
    pos = (0.0, 0.0)
    for i in range(30):
        decision = session.decide(pos, i + 1)
        if decision.finished:
            break
        assert decision.regime is Regime.CUSTOM and decision.step is not None
        assert 1.0 / pulse_duration(decision.pulse) == pytest.approx(1.3)  # the gait's rate
        d = base.predict(decision.step.shape).mean  # the robot climbs 15 % less, drifts 10 %
        step = Displacement(0.9 * d.dx, 0.85 * d.dy - 0.002)
        session.observe(decision.pulse, step)
        pos = (pos[0] + step.dx, pos[1] + step.dy)
    assert decision.reached, decision.message
    assert math.dist(pos, goal) <= 0.01
    assert session.pulses_sent <= first_total + 2
    assert model.jumps == session.pulses_sent  # every measured jump adapted the map


def test_a_pulse_is_predicted_as_the_one_after_the_last_a_reversal_rising_more():
    """A robot whose pulses carry over: a reversal rises 20 % more, a repeat 16 % less.

    (As the sim's 90 deg pulses at 1.3 Hz: +11 to +16 mm after a reversal, -10 to -19 mm after a
    pulse to the same side.)
    """
    from trident_gait.displacement_map import (
        AFTER_REVERSAL,
        AFTER_SAME,
        ContextMap,
        context_after,
        default_map_path,
        load_map,
    )
    from trident_gait.steering import ShapedSession

    base = load_map(default_map_path())
    model = ContextMap(base)
    config = PlannerConfig(tolerance=0.015, max_pulses=40, wall=Rect(-1.0, -1.0, 1.0, 100.0))
    errors = {AFTER_SAME: [], AFTER_REVERSAL: []}
    pos, last, pid = (0.0, 0.0), None, 0
    for goal_no in range(6):  # goals one after another, as a lab session steers them
        goal = (pos[0] + (0.15 if goal_no % 2 else -0.1), pos[1] + 0.3)
        session = ShapedSession(goal, pos, model, (), config, last_sign=last)
        for _ in range(40):
            pid += 1
            decision = session.decide(pos, pid)
            if decision.finished:
                break
            shape = decision.step.shape
            context = context_after(last, shape)
            d = base.predict(shape).mean
            gain = {AFTER_SAME: 0.84, AFTER_REVERSAL: 1.2}.get(context, 1.0)
            step = Displacement(d.dx, d.dy * gain)
            if goal_no >= 3 and context is not None:  # the contexts have been seen by now
                errors[context].append(abs(decision.step.step[1] - step.dy))
            session.observe(decision.pulse, step)
            pos, last = (pos[0] + step.dx, pos[1] + step.dy), math.copysign(1.0, shape.omega_c)
        assert decision.reached, f'goal {goal_no}: {decision.message}'
        assert math.dist(pos, goal) <= 0.015
    # the map of all jumps alone would be off by a fifth of the rise in each context
    for context, errs in errors.items():
        assert errs and np.median(errs) < 0.004, (context, errs)
    assert model.for_context(AFTER_REVERSAL).context is model.after[AFTER_REVERSAL]
    assert model.for_context(None) is model.every
