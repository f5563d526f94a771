"""Relative names, namespaces and frame prefixes (pure)."""
from __future__ import annotations

import pytest

from trident_common import names


def test_every_robot_name_is_relative_and_the_global_ones_absolute():
    relative = [names.JOINT_STATES, names.GAIT_PULSE, names.PULSE_STATUS, names.MOTOR_STATE,
                names.MOCAP_MARKERS, names.HEAD_POSE, names.JUMP_METRICS, names.GAIT_STATE,
                names.DIAGNOSTICS, names.ROBOT_DESCRIPTION, names.VISUALIZATION,
                names.STEER_PLAN, names.BACKEND_CLAIM, names.SET_GAIT, names.ENABLE, names.ESTOP,
                names.STEER]
    assert not [n for n in relative if n.startswith('/')]
    assert all(n.startswith('/') for n in (names.TF, names.TF_STATIC, names.CLOCK))


@pytest.mark.parametrize(('namespace', 'resolved', 'prefix'), [
    ('', '/trident/enable', ''), ('/', '/trident/enable', ''),
    ('r1', '/r1/trident/enable', 'r1/'), ('/lab/r_2', '/lab/r_2/trident/enable', 'lab/r_2/'),
])
def test_names_resolve_in_the_namespace(namespace, resolved, prefix):
    assert names.absolute(names.ENABLE, namespace) == resolved
    assert names.absolute(names.TF, namespace) == '/tf'
    assert names.frame_prefix(namespace) == prefix


@pytest.mark.parametrize(('namespace', 'rule'), [
    ('r1/', 'must not end with /'), ('a//b', r'empty token \(// is not allowed\)'),
    ('1robot', "token '1robot' starts with a digit"),
    ('my-robot', "token 'my-robot' may hold only letters, digits and _"),
    ('~r1', "token '~r1' may hold only letters"), ('r {1}', 'may hold only letters'),
])
def test_a_namespace_ros_would_refuse_is_refused_naming_the_rule(namespace, rule):
    with pytest.raises(names.NamespaceError, match=rule):
        names.check_namespace(namespace)
