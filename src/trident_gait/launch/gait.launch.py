"""Start gait_node with the packaged defaults (``ros2 launch trident_gait gait.launch.py``)."""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from trident_common_ros.launch_access import access_entities


def generate_launch_description() -> LaunchDescription:
    """Return the launch description: one gait_node, parameters from ``params_file``."""
    default_params = PathJoinSubstitution([FindPackageShare('trident_gait'), 'config',
                                           'gait.yaml'])
    return LaunchDescription([
        *access_entities(),  # LOCALHOST unless discovery_range / static_peers say otherwise
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='gait_node parameter YAML'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='stamp with /clock (sim faster than real time)'),
        Node(package='trident_gait', executable='gait_node', name='gait_node', output='screen',
             parameters=[LaunchConfiguration('params_file'),
                         {'use_sim_time': LaunchConfiguration('use_sim_time')}]),
    ])
