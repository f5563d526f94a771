"""Declare a node's parameters from one table; a wrong-typed value is one clear line, not a trace.

``declare_parameters(node, table)`` declares every entry with its descriptor and returns the
values. A start-up value (YAML file or ``-p``) is checked against the default's type first: an
integer where a double is meant is accepted and converted (``marker_drop_rate: 0``), anything
else raises :class:`ParameterError` naming the parameter, the file it came from when known, the
expected type and the allowed range. :func:`trident_common_ros.shutdown.spin_node` prints that
error as one line and exits 2.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
import pathlib
import sys
from typing import Any, Union

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
import yaml

Entry = tuple[str, Any, ParameterDescriptor]
Table = Union[Mapping[str, tuple[Any, ParameterDescriptor]], Iterable[Entry]]


class ParameterError(ValueError):
    """A start-up parameter value has the wrong type or is out of range (one-line message)."""


def _kind(value: object) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'integer'
    if isinstance(value, float):
        return 'double'
    if isinstance(value, str):
        return 'string'
    if isinstance(value, (list, tuple)):
        inner = {_kind(v) for v in value} or {'double'}
        return f'{inner.pop()} array' if len(inner) == 1 else 'mixed array'
    return type(value).__name__


def coerce(default: object, value: object) -> object:
    """Return ``value`` as the type of ``default`` (int -> double allowed), else TypeError."""
    want, got = _kind(default), _kind(value)
    if want == got:
        return list(value) if isinstance(value, tuple) else value
    if want == 'double' and got == 'integer':
        return float(value)
    if want == 'double array' and got in ('integer array', 'mixed array') and all(
            _kind(v) in ('integer', 'double') for v in value):
        return [float(v) for v in value]
    if isinstance(default, (list, tuple)) and not default and got.endswith('array'):
        return list(value)  # an empty default says nothing about the element type
    raise TypeError(f'expected {want}, got {got} {value!r}')


def _range_problem(value: object, descriptor: ParameterDescriptor) -> str | None:
    for ranges in (descriptor.floating_point_range, descriptor.integer_range):
        for r in ranges:
            if isinstance(value, (int, float)) and not isinstance(value, bool) and not (
                    r.from_value <= value <= r.to_value):
                return f'{value!r} outside [{r.from_value}, {r.to_value}]'
    return None


def _param_files(argv: Sequence[str]) -> list[str]:
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == '--params-file']


def value_source(node: Node, name: str, argv: Sequence[str] | None = None) -> str:
    """Return where the start-up value of ``name`` came from: a params file, ``-p``, or ''."""
    argv = sys.argv if argv is None else argv
    keys = {node.get_name(), node.get_fully_qualified_name(),
            node.get_fully_qualified_name().lstrip('/'), '/**'}
    found = ''
    for path in _param_files(argv):
        try:
            data = yaml.safe_load(pathlib.Path(path).read_text()) or {}
        except (OSError, yaml.YAMLError):
            continue
        for key in keys & set(data if isinstance(data, dict) else ()):
            if name in ((data[key] or {}).get('ros__parameters') or {}):
                found = path
    if any(a.startswith(f'{name}:=') for a in argv):
        return '-p'
    return found


def declare_parameters(node: Node, table: Table) -> dict[str, Any]:
    """Declare every parameter of ``table`` on ``node``; return ``{name: value}``.

    :param table: ``{name: (default, descriptor)}`` or ``[(name, default, descriptor), ...]``.
    :raises ParameterError: for a start-up value of the wrong type or out of its range.
    """
    entries = ([(n, d, desc) for n, (d, desc) in table.items()] if isinstance(table, Mapping)
               else list(table))
    overrides = node._parameter_overrides  # what --params-file and -p gave (rclpy keeps no API)
    values: dict[str, Any] = {}
    for name, default, descriptor in entries:
        value = default
        if name in overrides:
            try:
                value = coerce(default, overrides[name].value)
            except TypeError as err:
                raise ParameterError(_where(node, name, str(err))) from None
            problem = _range_problem(value, descriptor)
            if problem:
                raise ParameterError(_where(node, name, problem))
        node.declare_parameter(name, value, descriptor, ignore_override=True)
        values[name] = value
    return values


def parameter_error(node: Node, name: str, problem: str) -> ParameterError:
    """Return the error of a bad start-up value, naming the node, where it came from, and why."""
    return ParameterError(_where(node, name, problem))


def _where(node: Node, name: str, problem: str) -> str:
    source = value_source(node, name)
    origin = f' in {source}' if source and source != '-p' else (' given by -p' if source else '')
    return f'parameter {name!r} of {node.get_name()}{origin}: {problem}'
