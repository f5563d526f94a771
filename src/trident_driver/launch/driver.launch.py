"""Start the Trident driver (the emulator backend is trident_bringup's ``backend:=emulator``).

Arguments: ``port`` (default /dev/trident), ``telemetry_rate``, and who can reach the node:
``discovery_range`` (LOCALHOST), ``static_peers``, ``enclave``, ``keystore``
(docs/contract.md#who-can-command-the-robot).
"""
from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from trident_common import names
from trident_common_ros.launch_access import access_entities


def generate_launch_description() -> LaunchDescription:
    """Return the driver launch description."""
    config = os.path.join(get_package_share_directory('trident_driver'), 'config',
                          'driver.yaml')
    port = LaunchConfiguration('port')
    return LaunchDescription([
        *access_entities(),  # LOCALHOST unless discovery_range / static_peers say otherwise
        DeclareLaunchArgument('port', default_value=names.ROBOT_PORT,
                              description='serial port of the Teensy (path or glob, first '
                              "sorted match); /dev/trident is the udev rule's symlink"),
        DeclareLaunchArgument('telemetry_rate', default_value='200.0',
                              description='firmware TELEMETRY rate [Hz], 1..1000; one '
                              'JointState and MotorState per frame'),
        Node(package='trident_driver', executable='driver_node', name='driver_node',
             output='screen',
             parameters=[config, {'port': port,
                                  'telemetry_rate': LaunchConfiguration('telemetry_rate')}]),
    ])
