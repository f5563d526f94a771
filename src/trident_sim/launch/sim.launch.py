"""Start the simulated robot with the packaged defaults (config/sim_node.yaml).

    ros2 launch trident_sim sim.launch.py real_time_factor:=0.0 robot:=paper_fit

(Not runnable on machines without launch_ros; the same node runs as ``ros2 run trident_sim
sim_node --ros-args --params-file <share>/config/sim_node.yaml``.)
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from trident_common_ros.launch_access import access_entities


def generate_launch_description() -> LaunchDescription:
    """Declare the sim_node launch with its YAML defaults and a real_time_factor argument."""
    config = os.path.join(get_package_share_directory('trident_sim'), 'config',
                          'sim_node.yaml')
    rtf = LaunchConfiguration('real_time_factor')
    return LaunchDescription([
        *access_entities(),  # LOCALHOST unless discovery_range / static_peers say otherwise
        DeclareLaunchArgument('real_time_factor', default_value='1.0',
                              description='1 = real time, 0 = as fast as possible (+ /clock)'),
        # A robot profile (docs/model.md#profiles): the name goes to params_file, which
        # resolves it to trident_description's robot_NAME.yaml; a path works too.
        DeclareLaunchArgument('robot', default_value='printed',
                              description='robot profile: printed (the robot file) or '
                              'paper_fit, or a robot-file overlay path'),
        Node(package='trident_sim', executable='sim_node', name='sim_node',
             parameters=[config, {'real_time_factor': rtf,
                                  'params_file': LaunchConfiguration('robot')}],
             output='screen'),
    ])
