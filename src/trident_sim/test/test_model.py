from __future__ import annotations

from dataclasses import replace
import math
import time

import numpy as np
import pytest

from trident_common.pulse import Pulse
from trident_sim import dynamics as dyn
from trident_sim.controller import PulseCommand, pd_pair
from trident_sim.integrator import BatchIntegrator, PulseArrays, rest_state
from trident_sim.model import simulate_climb, simulate_jump
from trident_sim.params import ParamError, RobotParams
from trident_sim.plant import HybridPlant
from trident_sim.studies.identify import joint_angles_at

P = RobotParams()
VERTICAL = Pulse(math.radians(90), math.radians(1000), math.radians(900), 0.1)
LATERAL = Pulse(math.radians(50), math.radians(2000), math.radians(900), 0.1)
PASSIVE = replace(P, kp=0.0, kd=0.0)  # zero gains: zero torque whatever the command
SWING = np.array([-1.2, -2.0, -1.0])


def test_energy_is_conserved_in_stance_without_drag_or_torque():
    r = simulate_jump(PASSIVE, VERTICAL, drag=False, rtol=1e-11, atol=1e-13, theta0=SWING,
                      t_max=0.3)
    assert not r.lifted_off and np.all(r.tau == 0.0)
    assert np.ptp(r.theta[:, 0]) > 0.3  # the chain really swings
    e = r.series.energy(PASSIVE)
    assert np.max(np.abs(e - e[0])) < 1e-9


def test_energy_is_conserved_in_flight_without_drag_or_torque():
    integ = BatchIntegrator(PASSIVE, drag=False, rtol=1e-11, atol=1e-13)
    y0 = rest_state(1, SWING)
    y0[0, 5:7] = (0.4, 1.2)  # head thrown up the wall
    y0[0, 7:10] = (2.0, -1.0, 3.0)
    pa = PulseArrays(*(np.array([v]) for v in (1.0, 1.0, 1.0, 0.0)))
    out = integ.run(pa, y0, flight0=np.array([True]), record=True)
    tr = out.traces[0]
    assert all(tr.flight) and len(tr.t) > 10
    assert out.apex_time[0] == pytest.approx(1.2 / PASSIVE.g_wall, rel=0.05)
    y = np.array(tr.y)
    e = dyn.energy(PASSIVE, y[:, 2:5], y[:, 7:10], y[:, 0:2], y[:, 5:7])
    assert np.max(np.abs(e - e[0])) < 1e-9


def test_energy_gained_equals_motor_work_through_stance_and_flight():
    free = replace(P, joint_stop='none')  # the stops store and dissipate energy (test_stops.py)
    r = simulate_jump(free, VERTICAL, drag=False, rtol=1e-11, atol=1e-13)
    assert r.lifted_off and np.any(r.flight) and np.any(~r.flight)
    e = r.series.energy(free)
    assert r.work[-1, 0] == r.work_signed > 0.1
    # At every sample, in both phases, the energy gained is the motor work done so far.
    assert e - e[0] == pytest.approx(r.work[:, 0], abs=1e-9)
    # The recorded power integrates (trapezoid, coarse) to the same work.
    power = r.power.sum(axis=1)
    trap = np.sum(np.diff(r.t) * 0.5 * (power[1:] + power[:-1]))
    assert trap == pytest.approx(r.work_signed, rel=1e-2)


def test_hanging_chain_at_rest_stays_and_the_head_carries_three_link_weights():
    r = simulate_jump(PASSIVE, VERTICAL, t_max=0.2)
    assert not r.lifted_off
    assert r.theta == pytest.approx(np.full_like(r.theta, -math.pi / 2), abs=1e-12)
    assert r.forces[:, 0, 1] == pytest.approx(np.full(len(r.t), 3 * P.m * P.g_wall))


def test_mirrored_command_gives_same_rise_and_mirrored_lateral_displacement():
    left = simulate_jump(P, LATERAL)
    right = simulate_jump(P, replace(LATERAL, omega_c=-LATERAL.omega_c))
    assert left.apex_dx < -0.01  # + omega_c jumps left
    assert right.apex_dy == pytest.approx(left.apex_dy, abs=2e-8)  # rounding at rtol 1e-8
    assert right.apex_dx == pytest.approx(-left.apex_dx, abs=2e-8)
    mirrored = np.interp(left.t, right.t, -right.gamma[:, 0])
    assert mirrored == pytest.approx(left.gamma[:, 0], abs=1e-3)


def test_apex_converges_as_the_tolerance_tightens():
    dys = [simulate_jump(P, VERTICAL, rtol=r, atol=r * 1e-3).apex_dy
           for r in (1e-4, 1e-6, 1e-8, 1e-10)]
    diffs = np.abs(np.diff(dys))
    assert np.all(np.diff(diffs) < 0)  # every tightening changes the answer less
    assert diffs[0] > 1e-6 and diffs[-1] < 5e-8


def test_states_are_continuous_across_the_stance_to_flight_map():
    r = simulate_jump(P, LATERAL)
    k = int(np.flatnonzero(np.diff(r.flight.astype(int)) == 1)[0])
    assert r.t[k] == r.t[k + 1] == r.liftoff_time
    for a in (r.theta, r.theta_dot, r.head):
        assert a[k + 1] == pytest.approx(a[k], abs=0)
    assert r.head_vel[k + 1] == pytest.approx([0.0, 0.0], abs=0)
    pos_s, vel_s = dyn.com_state(P.L, r.theta[k], r.theta_dot[k], r.head[k], np.zeros(2))
    pos_f, vel_f = dyn.com_state(P.L, r.theta[k + 1], r.theta_dot[k + 1], r.head[k + 1],
                                 r.head_vel[k + 1])
    assert np.all(pos_s == pos_f) and np.all(vel_s == vel_f)
    # docs/model.md#transitions: the map for link 1's CoM relative to the head.
    th1, w1 = r.theta[k, 0], r.theta_dot[k, 0]
    half = P.L / 2
    assert pos_f[0] - r.head[k] == pytest.approx([half * math.cos(th1), half * math.sin(th1)])
    assert vel_f[0] == pytest.approx([-half * math.sin(th1) * w1, half * math.cos(th1) * w1])
    # In flight the wall reaction is gone and the head starts rising.
    assert np.all(r.forces[k + 1, 0] == 0.0)


def test_liftoff_is_found_at_the_compression_breakpoint_where_fy1_jumps_negative():
    r = simulate_jump(P, VERTICAL)
    t_bp = PulseCommand(VERTICAL).breakpoints[0]
    assert r.liftoff_time == t_bp
    k = int(np.flatnonzero(r.flight)[0])
    assert r.forces[k - 1, 0, 1] > 0.05  # just before the torque step the wall still pushes
    _, f = dyn.newton_euler_stance(P, r.theta[k], r.theta_dot[k], r.tau[k])
    assert f[0, 1] < 0.0  # with the extension torque the wall would have to pull


def test_weak_pulse_returns_no_liftoff_within_bounded_time():
    weak = replace(P, kp=0.005, kd=0.0005)
    start = time.perf_counter()
    r = simulate_jump(weak, VERTICAL)
    assert time.perf_counter() - start < 20.0
    assert not r.lifted_off
    assert (r.apex_dy, r.apex_dx, r.efficiency) == (0.0, 0.0, 0.0)
    assert math.isnan(r.liftoff_time) and r.specific_resistance == math.inf
    assert r.t[-1] == pytest.approx(PulseCommand(VERTICAL).duration + 0.25)


def test_jump_summary_figures_are_consistent():
    r = simulate_jump(P, VERTICAL)
    assert r.lifted_off and 0.0 < r.liftoff_time < r.apex_time
    assert 0.03 < r.apex_dy < 0.15
    assert r.head[-1] - r.head[0] == pytest.approx([r.apex_dx, r.apex_dy])
    assert r.work_positive >= r.work_signed > 0
    assert r.efficiency == pytest.approx(3 * P.m * P.g * r.apex_dy / r.work_signed)
    assert r.specific_resistance == pytest.approx(1 / r.efficiency)
    assert r.net_dy == r.apex_dy  # no slip by default
    assert abs(r.head_vel[-1, 1]) < 1e-9  # apex: vertical head velocity zero


@pytest.mark.parametrize('field,value', [('omega_e', 0.0), ('omega_e', -1.0),
                                         ('gamma_max', math.nan), ('omega_c', 0.0)])
def test_bad_pulse_raises_param_error_naming_the_field(field, value):
    with pytest.raises(ParamError, match=field):
        simulate_jump(P, replace(VERTICAL, **{field: value}))


def test_bad_tolerance_and_robot_parameters_are_named():
    with pytest.raises(ParamError, match='rtol'):
        simulate_jump(P, VERTICAL, rtol=0.0)
    with pytest.raises(ParamError, match='^L = '):
        simulate_jump(replace(P, L=-0.1), VERTICAL)
    with pytest.raises(ParamError, match='slip'):
        simulate_climb(P, [VERTICAL], slip=-0.01)


def test_climb_chains_pulses_and_applies_the_slip_at_each_reattachment():
    pulses = [replace(VERTICAL, omega_c=s * VERTICAL.omega_c, id=i)
              for i, s in enumerate((1, -1, 1, -1))]
    c = simulate_climb(P, pulses, slip=0.005)
    kinds = [k for _, k in c.events]
    assert kinds == ['liftoff', 'apex', 'attach'] * 4
    assert len(c.jumps) == 4 and all(j.lifted_off for j in c.jumps)
    for j in c.jumps:
        assert j.net_dy == pytest.approx(j.apex_dy - 0.005, abs=1e-9)
    assert c.net_dy == pytest.approx(c.head[-1, 1] - c.head[0, 1])
    assert np.all(np.diff(c.t) >= 0) and np.all(np.diff(c.pulse_start) > 0)
    # Alternating directions: lateral motion mostly cancels.
    assert abs(c.head[-1, 0]) < 0.5 * abs(c.jumps[0].apex_dx)


def test_plant_at_1khz_matches_the_model_jump_within_a_millimetre():
    r = simulate_jump(P, VERTICAL)
    plant = HybridPlant(P)
    cmd = PulseCommand(VERTICAL)
    while not any(k == 'apex' for _, k in plant.events):
        gc, wc, _ = cmd.sample(plant.state.t + 1e-12)
        plant.step(1e-3, pd_pair(gc, wc, *plant.joint_readings(), P))
        assert plant.state.t < 1.0
    apex_t = [t for t, k in plant.events if k == 'apex'][0]
    assert apex_t == pytest.approx(r.apex_time, abs=2e-3)
    assert plant.state.head == pytest.approx([r.apex_dx, r.apex_dy], abs=1e-3)


def test_jump_cut_off_in_flight_reports_lift_off_without_apex_figures():
    r = simulate_jump(P, VERTICAL, t_max=0.12)  # lift-off at 0.09 s, apex at ~0.18 s
    assert r.lifted_off and r.liftoff_time == pytest.approx(0.09)
    assert math.isnan(r.apex_time) and math.isnan(r.apex_dy)
    assert r.flight[-1] and r.t[-1] == pytest.approx(0.12)


def test_stiff_rest_follows_a_head_floating_through_the_rest_in_fewer_steps():
    # c_y x1.5 >= m*g': after the command the head lifts off again and floats through the rest
    # (docs/calibration.md#the-fit), held by the stiff drag; the Rosenbrock rest must follow
    # it as RK45 does (against a tight RK45 reference), in a fraction of the steps.
    robot = replace(P, c_y=1.5 * P.c_y, slip=0.007)
    deg = math.pi / 180
    pulses = [Pulse(50 * deg, s * 2000 * deg, 900 * deg, 0.3) for s in (1, -1)]
    arrays = PulseArrays(*(np.array([getattr(p, f) for p in pulses], float)
                           for f in ('gamma_max', 'omega_c', 'omega_e', 'rest_time')))
    end = arrays.breakpoints[:, 2]

    def run(stiff: bool, rtol: float) -> object:
        return BatchIntegrator(robot, rtol=rtol, atol=rtol * 1e-3, stiff_rest=stiff).run(
            arrays, rest_state(2), mode='climb', t_max=end, record=True)
    ref, rk, ros = run(False, 1e-9), run(False, 1e-6), run(True, 1e-6)
    t = np.linspace(0.0, end.min(), 4000)
    for k in range(2):
        assert [e for _, e in ros.events[k]] == [e for _, e in ref.events[k]]
        assert 'liftoff' in [e for te, e in ros.events[k] if te > arrays.breakpoints[k, 1]]
        # joint angles as calibrate samples them (Hermite between the steps), against the
        # reference: in the rest within 1e-4 rad (the encoder's noise is 1e-3); over the whole
        # pulse no worse than RK45 at the same tolerance (up to the landing's kink, where
        # both are off by the landing's shift, up to about 1 mrad)
        g_ref, g_rk, g_ros = (joint_angles_at(t, np.array(o.traces[k].t),
                                              np.array(o.traces[k].y)) for o in (ref, rk, ros))
        rest = t > arrays.breakpoints[k, 1]
        assert np.max(np.abs(g_ros - g_ref)[rest]) < 1e-4  # [rad]
        assert np.max(np.abs(g_ros - g_ref)) <= np.max(np.abs(g_rk - g_ref)) + 1e-5
        assert ros.y[k, 0:2] == pytest.approx(ref.y[k, 0:2], abs=2e-5)  # [m] the float's drift
    assert ros.n_steps.max() < 0.5 * rk.n_steps.max()
