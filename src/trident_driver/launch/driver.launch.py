"""Start the Trident driver (the emulator backend is trident_bringup's ``backend:=emulator``)."""
from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from trident_common import names


def generate_launch_description() -> LaunchDescription:
    """Return the driver launch description."""
    config = os.path.join(get_package_share_directory('trident_driver'), 'config',
                          'driver.yaml')
    port = LaunchConfiguration('port')
    return LaunchDescription([
        DeclareLaunchArgument('port', default_value=names.ROBOT_PORT,
                              description='serial port of the Teensy (path or glob, first '
                              'sorted match); /dev/trident is the udev rule\'s symlink'),
        DeclareLaunchArgument('telemetry_rate', default_value='200.0',
                              description='firmware TELEMETRY rate [Hz], 1..1000; one '
                              'JointState and MotorState per frame'),
        Node(package='trident_driver', executable='driver_node', name='driver_node',
             output='screen',
             parameters=[config, {'port': port,
                                  'telemetry_rate': LaunchConfiguration('telemetry_rate')}]),
    ])
