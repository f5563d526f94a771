"""Joint stops and the one-slip-per-landing rule (docs/joint_stops_and_slip.md)."""
from __future__ import annotations

from dataclasses import replace
import math

import numpy as np
import pytest

from trident_common.pulse import Pulse
from trident_sim.backend import SimBackend
from trident_sim.controller import PulseCommand, pd_pair
from trident_sim.model import simulate_climb, simulate_jump
from trident_sim.params import ParamError, RobotParams, load_params
from trident_sim.plant import HybridPlant
from trident_sim.stops import stop_torque, stop_torque_array

DEG = math.pi / 180
P = RobotParams()
OLD = RobotParams(joint_stop='none', slip_min_rise=0.0)  # the model before stops and the rule
VERTICAL_500 = Pulse(90 * DEG, 1000 * DEG, 500 * DEG, 0.1, id=1)
VERTICAL_500_RIGHT = Pulse(90 * DEG, -1000 * DEG, 500 * DEG, 0.1, id=2)


def test_joint_stop_none_reproduces_the_model_without_stops():
    """Figures printed by the code before joint stops existed (commit 8b5264f), same inputs.

    The adaptive integrator (solve_ivp) is exact only on one machine: numpy and scipy pick their
    SIMD kernels by CPU, and step-size control turns a last-digit difference into a few
    micrometres (seen: 0.04 um on a jump, 2.5 um over a two-pulse climb, between an Intel and an
    AMD machine). 10 um and 1e-4 rad are far below what the stop changes (5 mm per jump) and
    what the one-slip-per-landing rule changes (20 mm over this climb). The fixed-step plant
    behind sim_node is checked bit for bit below.
    """
    r = simulate_jump(OLD, VERTICAL_500)
    assert (r.apex_dy, r.apex_dx, float(r.theta[-1, 2])) == pytest.approx(
        (0.06301584721368489, -0.0768796621547712, -1.729493850496799), abs=1e-5)
    slipping = replace(OLD, slip=0.005)
    c = simulate_climb(slipping, [VERTICAL_500, VERTICAL_500_RIGHT])
    assert (c.net_dy, float(c.theta[-1, 1])) == pytest.approx(
        (0.10046936163027562, -1.7939091387726014), abs=1e-4)
    assert abs(c.net_dy - 0.10046936163027562) < 1e-5
    b = SimBackend(slipping)
    b.enable()
    b.submit(VERTICAL_500)
    b.submit(VERTICAL_500_RIGHT)
    for _ in range(700):
        b.tick()
    s = b.plant.state
    assert (float(s.head[1]), float(s.theta[2])) == (0.09990351755149131, -1.759518493132291)


def test_stop_holds_the_joints_near_the_limit_and_the_jump_reports_the_contact():
    free = simulate_jump(OLD, VERTICAL_500)
    stopped = simulate_jump(P, VERTICAL_500)
    # Without a stop joint 2 swings ~7 deg past -90 deg for ~40 ms (issue 17's figures).
    assert free.stop_penetration > 5 * DEG and free.stop_contact_time > 0.03
    assert 0.0 < stopped.stop_penetration < 1.5 * DEG
    assert 0.0 < stopped.stop_contact_time < 0.02
    assert np.max(np.abs(stopped.gamma)) == pytest.approx(P.joint_limit
                                                          + stopped.stop_penetration, abs=1e-9)
    # 63.0 -> 68.4 mm at (90 deg, 1000 deg/s, omega_E 500 deg/s), issue 17.
    assert free.apex_dy == pytest.approx(0.0630, abs=1e-4)
    assert stopped.apex_dy == pytest.approx(0.0684, abs=3e-4)


def test_stop_pushes_back_beyond_the_limit_and_never_pulls():
    lim = P.joint_limit
    assert stop_torque(lim - 0.01, 5.0, P) == 0.0
    assert stop_torque(lim + 0.01, 0.0, P) == pytest.approx(-P.stop_stiffness * 0.01)
    assert stop_torque(-lim - 0.01, 0.0, P) == pytest.approx(P.stop_stiffness * 0.01)
    # Leaving the stop faster than the spring relaxes: the damper would pull; the stop does not.
    assert stop_torque(lim + 0.001, -10.0, P) == 0.0
    assert stop_torque(-lim - 0.001, 10.0, P) == 0.0
    g = np.array([lim + 0.01, -lim - 0.02, 0.3, lim + 0.001])
    gd = np.array([1.0, -1.0, 0.0, -10.0])
    assert stop_torque_array(g, gd, P) == pytest.approx(
        [stop_torque(a, b, P) for a, b in zip(g, gd, strict=True)])


def test_an_undamped_stop_stores_the_energy_it_takes():
    spring = replace(P, stop_damping=0.0)
    r = simulate_jump(spring, VERTICAL_500, drag=False, rtol=1e-11, atol=1e-13)
    depth = np.maximum(np.abs(r.gamma) - P.joint_limit, 0.0)
    assert np.max(depth) > 0.5 * DEG
    stored = 0.5 * spring.stop_stiffness * np.sum(depth ** 2, axis=1)
    e = r.series.energy(spring) + stored
    assert e - e[0] == pytest.approx(r.work[:, 0], abs=1e-8)
    damped = simulate_jump(P, VERTICAL_500, drag=False, rtol=1e-11, atol=1e-13)
    lost = damped.work[-1, 0] - (damped.series.energy(P)[-1] - damped.series.energy(P)[0])
    assert lost > 1e-4  # the damper dissipates [J]


def test_plant_behind_sim_node_has_the_same_stop_as_the_model():
    plant = HybridPlant(P)
    cmd = PulseCommand(VERTICAL_500)
    while not any(kind == 'apex' for _, kind in plant.events):
        gc, wc, _ = cmd.sample(plant.state.t + 1e-12)
        plant.step(1e-3, pd_pair(gc, wc, *plant.joint_readings(), P))
    model = simulate_jump(P, VERTICAL_500)
    apex_y = plant.state.head[1]
    assert apex_y == pytest.approx(model.apex_dy, abs=1e-3)
    stats = plant.stop_stats
    assert stats.contacts >= 1
    assert stats.max_penetration == pytest.approx(model.stop_penetration, abs=0.3 * DEG)
    assert stats.contact_time == pytest.approx(model.stop_contact_time, abs=3e-3)


def test_joint_stop_model_is_checked_by_name():
    with pytest.raises(ParamError, match='joint_stop'):
        RobotParams(joint_stop='rubber')
    with pytest.raises(ParamError, match='stop_stiffness'):
        RobotParams(stop_stiffness=-1.0)
    assert load_params(joint_stop='none').stops is False


def test_micro_hops_no_longer_charge_a_slip_each():
    slipping = replace(P, slip=0.005)
    pulses = [VERTICAL_500, VERTICAL_500_RIGHT]
    every = simulate_climb(replace(slipping, slip_min_rise=0.0), pulses)
    once = simulate_climb(slipping, pulses)
    landings = sum(kind == 'attach' for _, kind in once.events)
    assert landings > 2  # micro-hops after each apex at omega_E 500 deg/s
    # One slip per pulse instead of one per landing.
    assert once.net_dy - every.net_dy == pytest.approx((landings - 2) * 0.005, abs=1e-4)


@pytest.mark.parametrize('omega_e', [500 * DEG, 900 * DEG])
def test_climb_equals_the_sum_of_its_single_jumps(omega_e):
    # Each single jump starts from the pose the climb settled in (the drag holds the chain
    # tilted after a lateral jump); 0.3 s rest lets the chain come to rest first.
    slipping = replace(P, slip=0.005)
    pulses = [Pulse(90 * DEG, s * 1000 * DEG, omega_e, 0.3, id=k)
              for k, s in enumerate((1, -1, 1))]
    climb = simulate_climb(slipping, pulses)
    singles = []
    for k, pulse in enumerate(pulses):
        i = np.searchsorted(climb.t, climb.pulse_start[k])
        assert np.max(np.abs(climb.theta_dot[i])) < 0.05  # at rest [rad/s]
        singles.append(simulate_jump(slipping, pulse, theta0=climb.theta[i]).net_dy)
    for got, want in zip([j.net_dy for j in climb.jumps], singles, strict=True):
        assert got == pytest.approx(want, abs=2e-4)  # 0.2 mm per pulse
    assert climb.net_dy == pytest.approx(sum(singles), abs=5e-4)
