import math

import pytest

from trident_common.pulse import JOINT_LIMIT, Pulse, PulseError, PulseLimits, validate_pulse


def ok_pulse(**kw):
    base = dict(gamma_max=math.radians(50), omega_c=math.radians(2000),
                omega_e=math.radians(900), rest_time=0.2)
    base.update(kw)
    return Pulse(**base)


def test_paper_regimes_are_within_limits():
    for gamma_deg, omega_deg in ((90, 1000), (90, -1000), (50, 2000), (50, -2000)):
        p = ok_pulse(gamma_max=math.radians(gamma_deg), omega_c=math.radians(omega_deg))
        assert validate_pulse(p) is p


def test_no_load_speed_scales_with_supply_voltage():
    """The pulse speed limit is the no-load speed at the 11 V supply, worked out by hand.

    410 RPM at 6 V (Pololu 2361) is 410 / 60 rev/s * 6.2832 rad/rev = 42.935 rad/s; at 11 V a
    DC motor's no-load speed scales with voltage: 42.935 * 11 / 6 = 78.714 rad/s (4510 deg/s).
    """
    assert PulseLimits().omega_max == pytest.approx(78.714, abs=1e-3)
    # The same limit seen through validation: just under it passes, just over it is refused.
    assert validate_pulse(ok_pulse(omega_c=78.70, omega_e=78.70)).omega_c == 78.70
    with pytest.raises(PulseError, match=r'\|omega_c\| 78\.73 rad/s exceeds .* 78\.71 rad/s'):
        validate_pulse(ok_pulse(omega_c=-78.73))
    with pytest.raises(PulseError, match=r'omega_e 78\.73 rad/s exceeds'):
        validate_pulse(ok_pulse(omega_e=78.73))


@pytest.mark.parametrize('field,value,match', [
    ('gamma_max', math.radians(91), 'gamma_max .* joint limit'),
    ('gamma_max', 0.0, 'gamma_max'),
    ('gamma_max', -0.1, 'gamma_max'),
    ('omega_c', math.nan, 'omega_c is nan'),
    ('omega_c', 0.0, 'omega_c is 0'),
    ('omega_c', -100.0, r'\|omega_c\| .* no-load speed'),
    ('omega_e', 0.0, 'omega_e'),
    ('omega_e', 100.0, 'omega_e .* no-load speed'),
    ('rest_time', -1.0, 'rest_time'),
    ('rest_time', math.inf, 'rest_time is inf'),
])
def test_out_of_range_pulse_names_the_field(field, value, match):
    with pytest.raises(PulseError, match=match):
        validate_pulse(ok_pulse(**{field: value}))


def test_joint_limit_itself_is_allowed():
    validate_pulse(ok_pulse(gamma_max=JOINT_LIMIT))
