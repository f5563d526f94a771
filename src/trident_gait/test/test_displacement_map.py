from __future__ import annotations

import math

import numpy as np
import pytest

from trident_gait.displacement import Displacement, TableError
from trident_gait.displacement_map import (
    AdaptiveMap,
    DisplacementMap,
    Shape,
    default_map_path,
    load_map,
)

DEG = math.pi / 180.0
G = np.array([30.0, 60.0, 90.0]) * DEG
W = np.array([500.0, 1500.0, 2500.0]) * DEG
E = np.array([600.0, 1200.0]) * DEG


def linear_map(spread: float = 0.001) -> DisplacementMap:
    """A map linear in every axis, so linear interpolation must reproduce it exactly."""
    g, w, e = np.meshgrid(G, W, E, indexing='ij')
    dx = -0.02 * g - 0.001 * w + 0.0005 * e
    dy = 0.05 * g - 0.0008 * w + 0.0002 * e
    return DisplacementMap(G, W, E, dx, dy, np.full(dx.shape, spread), 0.5 * g * spread)


def exact(shape: Shape) -> tuple[float, float]:
    sign = 1.0 if shape.omega_c > 0 else -1.0
    w = abs(shape.omega_c)
    return (sign * (-0.02 * shape.gamma_max - 0.001 * w + 0.0005 * shape.omega_e),
            0.05 * shape.gamma_max - 0.0008 * w + 0.0002 * shape.omega_e)


@pytest.mark.parametrize('shape', [Shape(45 * DEG, 1000 * DEG, 900 * DEG),
                                   Shape(72 * DEG, -2200 * DEG, 700 * DEG),
                                   Shape(30 * DEG, 500 * DEG, 600 * DEG)])
def test_interpolation_is_exact_for_a_linear_map_and_mirrors_negative_omega_c(shape):
    pred = linear_map().predict(shape)
    dx, dy = exact(shape)
    assert pred.mean.dx == pytest.approx(dx, abs=1e-12)
    assert pred.mean.dy == pytest.approx(dy, abs=1e-12)
    assert pred.spread.dy == pytest.approx(0.5 * shape.gamma_max * 0.001, abs=1e-12)


def test_interpolation_between_nodes_of_a_curved_map_lies_between_them():
    m = linear_map()
    dy = m.dy.copy()
    dy[1, 1, :] += 0.01  # a bump at (60 deg, 1500 deg/s)
    bumped = DisplacementMap(G, W, E, m.dx, dy, m.dx_std, m.dy_std)
    at = bumped.predict(Shape(60 * DEG, 1500 * DEG, 600 * DEG)).mean.dy
    half = bumped.predict(Shape(45 * DEG, 1500 * DEG, 600 * DEG)).mean.dy
    plain = m.predict(Shape(45 * DEG, 1500 * DEG, 600 * DEG)).mean.dy
    assert at == pytest.approx(m.predict(Shape(60 * DEG, 1500 * DEG, 600 * DEG)).mean.dy + 0.01)
    assert half == pytest.approx(plain + 0.005)  # halfway to the bump: half of it


def test_outside_the_limits_is_clamped_to_the_edge():
    m = linear_map()
    edge = m.predict(Shape(90 * DEG, 2500 * DEG, 1200 * DEG)).mean
    beyond = m.predict(Shape(120 * DEG, 4000 * DEG, 3000 * DEG)).mean
    assert (beyond.dx, beyond.dy) == pytest.approx((edge.dx, edge.dy))


def test_a_single_valued_axis_is_constant_along_it():
    m = linear_map()
    one = DisplacementMap(G, W, E[:1], m.dx[..., :1], m.dy[..., :1], m.dx_std[..., :1],
                          m.dy_std[..., :1])
    a = one.predict(Shape(45 * DEG, 1000 * DEG, 300 * DEG)).mean
    b = one.predict(Shape(45 * DEG, 1000 * DEG, 2000 * DEG)).mean
    assert a == b
    assert a.dx == pytest.approx(exact(Shape(45 * DEG, 1000 * DEG, E[0]))[0])


def test_vectorised_prediction_matches_one_by_one():
    m = linear_map()
    shapes = [Shape(35 * DEG, -700 * DEG, 650 * DEG), Shape(88 * DEG, 2400 * DEG, 1100 * DEG)]
    rows = m.predict_arrays(np.array([s.gamma_max for s in shapes]),
                            np.array([s.omega_c for s in shapes]),
                            np.array([s.omega_e for s in shapes]))
    for row, s in zip(rows, shapes, strict=True):
        p = m.predict(s)
        assert tuple(row) == pytest.approx((p.mean.dx, p.mean.dy, p.spread.dx, p.spread.dy))


def test_malformed_maps_are_named(tmp_path):
    with pytest.raises(TableError, match='not found'):
        load_map(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('gamma_max: [0.5, 1.0]\nomega_c: [10.0]\nomega_e: [15.0]\n'
                   'dx: [[[0.0]], [[0.0]]]\ndy: [[[0.0]], [[0.0]]]\ndx_std: [[[0.0]]]\n'
                   'dy_std: [[[0.0]], [[0.0]]]\n')
    with pytest.raises(TableError, match='dx_std must have shape'):
        load_map(bad)
    bad.write_text('gamma_max: [0.5]\n')
    with pytest.raises(TableError, match="lacks the field 'omega_c'"):
        load_map(bad)
    m = linear_map()
    with pytest.raises(TableError, match='NaN'):
        DisplacementMap(G, W, E, m.dx * np.nan, m.dy, m.dx_std, m.dy_std)


def test_shipped_map_covers_the_pulse_limits_with_its_spread():
    m = load_map(default_map_path())
    b = m.bounds
    assert b['gamma_max'][1] == pytest.approx(90 * DEG, abs=1e-5)
    assert b['omega_c'][1] <= 2460 * DEG  # the 75:1 motor's no-load speed
    assert m.omega_e.size >= 2
    assert np.all(m.dy_std > 0) and np.all(m.dx_std > 0)
    # the regimes' pulses are on the map, where the old table put them (within 15 mm: the map
    # is a mean over robots that slip, the table one robot that does not)
    vertical = m.predict(Shape(90 * DEG, 1000 * DEG, 900 * DEG)).mean
    assert vertical.dy == pytest.approx(0.084, abs=0.015)
    assert vertical.dx < -0.03  # positive omega_c jumps left


def test_adaptation_follows_the_robot_where_it_pulses_and_elsewhere_less():
    base = linear_map(spread=0.003)
    model = AdaptiveMap(base, prior_weight=3.0, memory=20)
    here = Shape(60 * DEG, 1500 * DEG, 900 * DEG)
    far = Shape(30 * DEG, 500 * DEG, 600 * DEG)
    truth = Displacement(base.predict(here).mean.dx * 0.8, base.predict(here).mean.dy - 0.01)
    rng = np.random.default_rng(1)
    for _ in range(100):
        model.update(here, Displacement(truth.dx + rng.normal(0, 2e-4),
                                        truth.dy + rng.normal(0, 2e-4)))
    learnt = model.predict(here)
    assert learnt.mean.dy == pytest.approx(truth.dy, abs=1e-3)
    assert learnt.mean.dx == pytest.approx(truth.dx, abs=1e-3)
    # the spread follows the robot's scatter (0.2 mm), down from the map's prior (3 mm in dx)
    assert learnt.spread.dx < 0.0015
    assert learnt.spread.dy < base.predict(here).spread.dy
    # an unvisited region takes the global residual, with the prior's weight held back
    moved = model.predict(far).mean.dy - base.predict(far).mean.dy
    assert -0.01 < moved < -0.005
    # the mirrored shape learns the same jump mirrored
    mirror = model.predict(Shape(here.gamma_max, -here.omega_c, here.omega_e)).mean
    assert mirror.dx == pytest.approx(-truth.dx, abs=1e-3)
    with pytest.raises(ValueError, match='not finite'):
        model.update(here, Displacement(math.nan, 0.0))


def test_a_context_is_as_unsure_as_all_jumps_where_none_of_its_own_went():
    from trident_gait.displacement_map import AFTER_REVERSAL, AFTER_SAME, ContextMap

    base = linear_map(spread=0.001)
    model = ContextMap(base, prior_weight=3.0, memory=20)
    here = Shape(60 * DEG, 1500 * DEG, 900 * DEG)
    far = Shape(90 * DEG, 500 * DEG, 600 * DEG)
    rng = np.random.default_rng(2)
    mean = base.predict(here).mean
    for i in range(30):  # the same side scatters little, a reversal 8 mm: all jumps see both
        context = AFTER_SAME if i % 2 else AFTER_REVERSAL
        scatter = 0.0005 if context == AFTER_SAME else 0.008
        model.update(here, Displacement(mean.dx + rng.normal(0, scatter),
                                        mean.dy + rng.normal(0, scatter)), context)
    same = model.for_context(AFTER_SAME)
    assert same.context.local_jumps(here.gamma_max, here.omega_c, here.omega_e)[0] > 5
    assert same.context.local_jumps(far.gamma_max, far.omega_c, far.omega_e)[0] == 0.0
    every = model.every.predict(far).spread
    # where its own jumps went, the context's own spread; where none did, all jumps'
    assert same.predict(here).spread.dy < 0.5 * model.every.predict(here).spread.dy
    assert same.predict(far).spread.dy == pytest.approx(every.dy)
    assert same.predict(far).spread.dx == pytest.approx(every.dx)
