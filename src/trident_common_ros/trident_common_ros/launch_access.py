"""The ROS-access launch arguments every Trident launch file declares.

docs/contract.md#who-can-command-the-robot.

``discovery_range`` (default LOCALHOST), ``static_peers``, ``enclave`` and ``keystore``: what
they mean is :mod:`trident_common.ros_access`. A launch file puts :func:`access_entities` before
its nodes; their environment is then set in the launch context before any node starts.
"""
from __future__ import annotations

from launch import LaunchContext
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration

from trident_common.ros_access import ACCESS_ARGUMENTS, Access


def environment_actions(access: Access) -> list[SetEnvironmentVariable]:
    """Return the actions that give the nodes launched after them ``access``'s environment."""
    return [SetEnvironmentVariable(name, value) for name, value in access.environment().items()]


def _apply(context: LaunchContext) -> list[SetEnvironmentVariable]:
    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in ACCESS_ARGUMENTS}
    return environment_actions(Access.from_strings(values))  # AccessError: launch names it


def access_entities() -> list[DeclareLaunchArgument | OpaqueFunction]:
    """Return the access arguments' declarations and the action that applies them."""
    return [*(DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
              for a in ACCESS_ARGUMENTS), OpaqueFunction(function=_apply)]
