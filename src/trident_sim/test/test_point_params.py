"""Per-point parameters in one batch (trident_sim.point_params): each point gets its own robot."""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest

from trident_common.pulse import Pulse
from trident_sim.params import RobotParams
from trident_sim.point_params import POINT_FIELDS, PointParams
from trident_sim.studies.identify import simulate_jumps, simulate_variants
from trident_sim.studies.recordings import MeasuredJump

BASE = RobotParams()
DEG = math.pi / 180
# Every point field changed at once in the third variant, with stops acting (90 deg pulses
# reach them), so a field the batch ignored would show in that variant's traces.
VARIANTS = [
    BASE,
    replace(BASE, c_y=1.5 * BASE.c_y, slip=0.007),
    replace(BASE, c_x=2.0 * BASE.c_x, k_isf=1.2 * BASE.k_isf, tau_stall=0.85 * BASE.tau_stall,
            omega_nl=1.1 * BASE.omega_nl, kp=1.2 * BASE.kp, kd=0.8 * BASE.kd,
            stop_stiffness=0.5 * BASE.stop_stiffness, slip=0.003),
]


def jump(gamma_deg: float, omega_c_deg: float, omega_e_deg: float) -> MeasuredJump:
    """A jump to simulate: sample times only (the measured values are not used here)."""
    t = np.linspace(0.0, 0.4, 81)
    return MeasuredJump(source='test', pulse=Pulse(gamma_deg * DEG, omega_c_deg * DEG,
                                                   omega_e_deg * DEG, 0.0),
                        theta0=np.full(3, -math.pi / 2), t=t, gamma=np.zeros((t.size, 2)),
                        t_head=t, apex_dy=0.0, net_dx=0.0, net_dy=0.0,
                        t_current=t, current=np.zeros((t.size, 2)),
                        current_rest=np.zeros((0, 2)))


JUMPS = [jump(90, 1000, 900), jump(50, -2000, 900), jump(90, 1000, 500)]


def test_each_variant_in_a_small_batch_is_exactly_its_own_simulation():
    # 3 variants x 3 jumps = 9 points: the pure-float path, point by point, as alone.
    together = simulate_variants(VARIANTS, JUMPS)
    for variant, sim in zip(VARIANTS, together, strict=True):
        alone = simulate_jumps(variant, JUMPS)
        for k in range(len(JUMPS)):
            np.testing.assert_array_equal(sim.gamma[k], alone.gamma[k])
            np.testing.assert_array_equal(sim.current[k], alone.current[k])
        np.testing.assert_array_equal(sim.net_dy, alone.net_dy)
    # ... and the variants really are different robots.
    assert abs(together[1].net_dy[0] - together[0].net_dy[0]) > 5e-3
    assert np.abs(together[2].gamma[0] - together[0].gamma[0]).max() > 5e-2


def test_each_variant_in_a_large_batch_matches_a_batch_of_its_own_of_that_size():
    # 3 variants x 8 jumps = 24 points: the numpy path (SMALL_BATCH), compared with 24 points
    # of one robot. Not bit for bit: the points that are left in the tail (and so the switch
    # to the float path) differ. The hybrid events amplify that rounding: the same robot as
    # 8 points (float path) against 24 (numpy) differs by up to 3 mrad in one jump's trace
    # (a micro-hop that happens or not), so a batch of its own of the same size is the
    # reference; the two agree within 0.1 mrad, where the variants differ by 12 mrad or more.
    jumps = (JUMPS * 3)[:8]
    together = simulate_variants(VARIANTS, jumps)
    for variant, sim in zip(VARIANTS, together, strict=True):
        own = simulate_jumps(variant, jumps * 3)
        for k in range(len(jumps)):
            assert np.abs(sim.gamma[k] - own.gamma[k]).max() < 5e-4
            assert abs(sim.net_dy[k] - own.net_dy[k]) < 1e-5
    for i, j in ((0, 1), (0, 2), (1, 2)):
        assert min(np.abs(together[i].gamma[k] - together[j].gamma[k]).max()
                   for k in range(len(jumps))) > 1e-2, (i, j)


def test_points_may_differ_only_in_the_point_fields():
    assert set(POINT_FIELDS) <= {f for f in RobotParams.__dataclass_fields__}
    with pytest.raises(ValueError, match='point 1 has L = .*only c_x, c_y'):
        PointParams.of([BASE, replace(BASE, L=1.1 * BASE.L)])
    view = PointParams.of(VARIANTS)
    assert view.k_isf.shape == (3, 1) and view.m == BASE.m
    assert view.inertia[2, 0] == pytest.approx(replace(BASE, k_isf=1.2 * BASE.k_isf).inertia)
    assert view.take(np.array([2, 0])).which.tolist() == [2, 0]
