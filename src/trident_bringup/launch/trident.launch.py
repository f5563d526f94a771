"""Start the Trident node set: ``ros2 launch trident_bringup trident.launch.py backend:=sim``.

The nodes and their parameters come from :mod:`trident_bringup.description`, the same
description ``ros2 run trident_bringup bringup`` uses, so both start identical node sets, in the
same ROS environment (``discovery_range`` LOCALHOST by default, ``static_peers``, ``enclave``,
``keystore``: docs/contract.md#who-can-command-the-robot).
"""
from __future__ import annotations

from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from trident_bringup.description import LAUNCH_ARGUMENTS, BringupOptions, NodeSpec, describe
from trident_bringup.launcher import command_line
from trident_common_ros.launch_access import environment_actions


def spec_action(spec: NodeSpec) -> Node | ExecuteProcess:
    """Return the launch action that starts ``spec``."""
    if not spec.is_ros_node:  # the emulator: its installed executable, no `ros2 run` shell
        return ExecuteProcess(cmd=command_line(spec), output='screen', name=spec.executable)
    return Node(package=spec.package, executable=spec.executable, name=spec.name,
                namespace=spec.namespace, remappings=list(spec.remappings),
                parameters=[*spec.param_files, dict(spec.parameters)],
                arguments=list(spec.arguments), output='screen')


def _nodes(context: LaunchContext) -> list:
    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in LAUNCH_ARGUMENTS}
    options = BringupOptions.from_strings(values)
    # the environment first: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST unless told otherwise
    return [*environment_actions(options.access),
            *(spec_action(spec) for spec in describe(options))]


def generate_launch_description() -> LaunchDescription:
    """Declare every bringup argument (with its description) and start the described nodes."""
    return LaunchDescription([
        *(DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
          for a in LAUNCH_ARGUMENTS),
        OpaqueFunction(function=_nodes),
    ])
