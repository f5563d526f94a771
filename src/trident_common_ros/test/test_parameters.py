"""declare_parameters: one table, int accepted for double, wrong types refused in one line."""
from __future__ import annotations

import pytest
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.parameter import Parameter

from trident_common_ros.parameters import (
    ParameterError,
    coerce,
    declare_parameters,
    value_source,
)

RATE = ParameterDescriptor(description='rate [Hz]', floating_point_range=[
    FloatingPointRange(from_value=1.0, to_value=100.0)])
TABLE = {'rate': (10.0, RATE), 'name': ('a', ParameterDescriptor()),
         'origin': ([0.0, 0.0, 0.0], ParameterDescriptor()), 'count': (3, ParameterDescriptor())}


def node_with(make_node, **overrides):
    return make_node('probe', parameter_overrides=[Parameter(k, value=v)
                                                   for k, v in overrides.items()])


def test_defaults_and_overrides_are_declared_and_returned(make_node):
    node = node_with(make_node, rate=20.0, name='b')
    values = declare_parameters(node, TABLE)
    assert values == {'rate': 20.0, 'name': 'b', 'origin': [0.0, 0.0, 0.0], 'count': 3}
    assert node.get_parameter('rate').value == 20.0
    assert node.describe_parameter('rate').description == 'rate [Hz]'


def test_an_integer_for_a_double_is_accepted_as_a_double(make_node):
    node = node_with(make_node, rate=5, origin=[1, 2, 3])
    values = declare_parameters(node, TABLE)
    assert values['rate'] == 5.0 and isinstance(values['rate'], float)
    assert node.get_parameter('origin').value == [1.0, 2.0, 3.0]
    assert node.get_parameter('rate').type_ == Parameter.Type.DOUBLE


@pytest.mark.parametrize('name,value,match', [
    ('rate', 'fast', r"^parameter 'rate' of probe: expected double, got string 'fast'$"),
    ('count', 2.5, r"^parameter 'count' of probe: expected integer, got double 2\.5$"),
    ('rate', True, r"^parameter 'rate' of probe: expected double, got bool True$"),
    ('rate', 1000.0, r"^parameter 'rate' of probe: 1000\.0 outside \[1\.0, 100\.0\]$"),
    ('origin', ['x'], r"expected double array, got string array \['x'\]"),
])
def test_a_wrong_value_raises_one_line_naming_parameter_and_type(make_node, name, value,
                                                                  match):
    node = node_with(make_node, **{name: value})
    with pytest.raises(ParameterError, match=match) as err:
        declare_parameters(node, TABLE)
    assert '\n' not in str(err.value)


def test_the_source_of_a_value_is_the_params_file_that_sets_it(make_node, tmp_path):
    node = make_node('probe')
    first, second = tmp_path / 'a.yaml', tmp_path / 'b.yaml'
    first.write_text('probe:\n  ros__parameters:\n    rate: 1\n')
    second.write_text('/**:\n  ros__parameters:\n    name: x\n')
    argv = ['exe', '--ros-args', '--params-file', str(first), '--params-file', str(second)]
    assert value_source(node, 'rate', argv) == str(first)
    assert value_source(node, 'name', argv) == str(second)
    assert value_source(node, 'count', argv) == ''
    assert value_source(node, 'rate', [*argv, '-p', 'rate:=2']) == '-p'


def test_coerce_keeps_matching_types_and_refuses_the_rest():
    assert coerce(1.0, 2) == 2.0 and coerce('a', 'b') == 'b' and coerce([], ['x']) == ['x']
    with pytest.raises(TypeError):
        coerce(1, 1.5)
