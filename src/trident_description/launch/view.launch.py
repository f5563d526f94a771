"""See the robot: ``ros2 launch trident_description view.launch.py`` (beside a bringup or a bag).

Starts description.launch.py (robot_description, TF, markers) unless ``description:=false``
(a bag already carries them), and RViz with ``rviz/trident.rviz`` where rviz2 is installed.
Without RViz, open ``foxglove/trident.json`` in Foxglove (connect to the running ROS graph, or
open a recorded bag).
"""
from __future__ import annotations

import os

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription, LogInfo, OpaqueFunction
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from trident_common_ros.launch_access import access_entities

PACKAGE = 'trident_description'
FORWARDED = ('namespace', 'frame_prefix', 'robot_overlays', 'use_sim_time')


def _actions(context: LaunchContext) -> list:
    share = get_package_share_directory(PACKAGE)
    actions: list = []
    if LaunchConfiguration('description').perform(context).lower() in ('true', '1'):
        actions.append(IncludeLaunchDescription(
            PythonLaunchDescriptionSource(os.path.join(share, 'launch', 'description.launch.py')),
            launch_arguments={k: LaunchConfiguration(k) for k in FORWARDED}.items()))
    try:
        get_package_share_directory('rviz2')
    except PackageNotFoundError:
        actions.append(LogInfo(msg='rviz2 is not installed: open '
                               f'{os.path.join(share, "foxglove", "trident.json")} in Foxglove'))
        return actions
    sim_time = LaunchConfiguration('use_sim_time').perform(context).lower() in ('true', '1')
    actions.append(Node(package='rviz2', executable='rviz2', output='screen',
                        arguments=['-d', os.path.join(share, 'rviz', 'trident.rviz')],
                        parameters=[{'use_sim_time': sim_time}]))
    return actions


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments; start the description and RViz."""
    return LaunchDescription([
        *access_entities(),  # RViz and the included description: LOCALHOST by default
        DeclareLaunchArgument('description', default_value='true',
                              description='start robot_description, TF and markers (false '
                              'when a bringup or a bag already provides them)'),
        DeclareLaunchArgument('namespace', default_value=''),
        DeclareLaunchArgument('frame_prefix', default_value=''),
        DeclareLaunchArgument('robot_overlays', default_value=''),
        DeclareLaunchArgument('use_sim_time', default_value='false'),
        OpaqueFunction(function=_actions),
    ])
