"""Start the Trident driver (and optionally the firmware emulator on a pty link)."""
from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.substitutions import ExecutableInPackage


def generate_launch_description() -> LaunchDescription:
    """Return the driver launch description; ``emulate:=true`` adds teensy_emulator."""
    config = os.path.join(get_package_share_directory('trident_driver'), 'config',
                          'driver.yaml')
    port = LaunchConfiguration('port')
    return LaunchDescription([
        DeclareLaunchArgument('port', default_value='/dev/serial/by-id/*Teensy*',
                              description='serial port of the Teensy (path or glob, first '
                              'sorted match); with emulate:=true, where the pty link is made'),
        DeclareLaunchArgument('emulate', default_value='false',
                              description='run teensy_emulator with a pty linked at port'),
        DeclareLaunchArgument('telemetry_rate', default_value='200.0',
                              description='firmware TELEMETRY rate [Hz], 1..1000; one '
                              'JointState and MotorState per frame'),
        # the executable itself, not `ros2 run`: ros2run does not pass SIGTERM on to its child
        ExecuteProcess(cmd=[ExecutableInPackage('teensy_emulator', 'trident_driver'),
                            '--link', port],
                       condition=IfCondition(LaunchConfiguration('emulate')), output='screen'),
        Node(package='trident_driver', executable='driver_node', name='driver_node',
             output='screen',
             parameters=[config, {'port': port,
                                  'telemetry_rate': LaunchConfiguration('telemetry_rate')}]),
    ])
