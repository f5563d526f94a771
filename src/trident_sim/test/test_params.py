from __future__ import annotations

from dataclasses import fields
import math

import pytest

from trident_common.robot import default_robot
from trident_sim.params import MOTOR_PRESETS, ParamError, RobotParams, load_params


def test_defaults_are_the_robot_file():
    r = default_robot()
    p = RobotParams()
    assert load_params() == p == RobotParams.from_robot(r)
    assert (p.L, p.m, p.k_isf, p.c_x, p.c_y) == (r.link.length, r.link.mass,
                                                 r.link.inertia_scale, r.drag.lateral,
                                                 r.drag.vertical)
    assert (p.alpha, p.g, p.kp, p.kd, p.k_t) == (r.wall.tilt, r.gravity, r.kp, r.kd,
                                                 r.torque_constant)


def test_motor_presets_are_the_robot_files():
    r = default_robot()
    assert set(MOTOR_PRESETS) == set(r.motor_names) == {'50:1', '75:1', '100:1'}
    for name, preset in MOTOR_PRESETS.items():
        assert preset.omega_nl == r.preset(name).no_load_speed
        assert preset.k_t == pytest.approx(r.preset(name).stall_torque / 1.6)
        assert preset.source


def test_motor_preset_changes_speed_and_stall_torque():
    slow = load_params(motor='100:1')
    fast = load_params(motor='50:1')
    assert slow.omega_nl < RobotParams().omega_nl < fast.omega_nl
    assert slow.tau_stall > RobotParams().tau_stall > fast.tau_stall
    assert slow.omega_nl == pytest.approx(320 * 2 * math.pi / 60)
    assert RobotParams().with_motor('100:1') == slow


def test_derived_quantities():
    p = RobotParams()
    assert p.inertia == pytest.approx(2 * 0.054 * 0.182 ** 2 / 12)
    assert p.g_wall == pytest.approx(9.81 * math.cos(math.radians(20)))
    assert p.total_mass == pytest.approx(0.162)


@pytest.mark.parametrize('name,value', [('L', 0.0), ('L', -0.1), ('m', 0.0), ('m', -1.0),
                                        ('kp', -1.0), ('v_eps', 0.0), ('L', math.nan),
                                        ('c_y', math.inf)])
def test_non_physical_value_raises_param_error_naming_it(name, value):
    with pytest.raises(ParamError, match=rf'^{name} = '):
        RobotParams(**{name: value})


def test_load_params_override_is_validated():
    with pytest.raises(ParamError, match='m = '):
        load_params(m=-0.054)
    assert load_params(L=0.1).L == 0.1


def test_unknown_key_and_motor_and_missing_file_are_named(tmp_path):
    with pytest.raises(ParamError, match="unknown parameter 'length'"):
        load_params(length=0.2)
    with pytest.raises(ParamError, match="motor '30:1' unknown"):
        load_params(motor='30:1')
    with pytest.raises(ParamError, match='cannot read robot file'):
        load_params(str(tmp_path / 'absent.yaml'))
    bad = tmp_path / 'bad.yaml'
    bad.write_text('robot:\n  L: 0.15\n')
    with pytest.raises(ParamError, match="unknown field 'robot.L'"):
        load_params(str(bad))


def test_a_robot_file_overlay_changes_only_what_it_names(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('link:\n  length: 0.15\ncontrol:\n  kd: {value: 0.05, source: tuned}\n')
    p = load_params(str(f))
    assert (p.L, p.kd, p.m) == (0.15, 0.05, RobotParams().m)
    assert {f.name for f in fields(p)} >= {'L', 'm', 'alpha', 'k_t', 'joint_limit'}
