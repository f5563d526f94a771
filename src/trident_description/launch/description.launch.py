"""Robot description, TF and markers: ``ros2 launch trident_description description.launch.py``.

Uses the stock robot_state_publisher where it is installed (apt ROS 2), with the URDF generated
from the robot file, else this package's ``state_publisher`` (same topics, same frames); starts
the ``visualizer`` (MarkerArray). Arguments: ``namespace``, ``frame_prefix``, ``robot_overlays``
(comma-separated robot-file overlays), ``use_sim_time``, and the ROS access arguments
(``discovery_range``, ``static_peers``, ``enclave``, ``keystore``:
docs/contract.md#who-can-command-the-robot).
"""
from __future__ import annotations

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from trident_common_ros.launch_access import access_entities
from trident_description.description import load_description

ARGUMENTS = (
    ('namespace', '', 'ROS namespace of the robot (e.g. r1)'),
    ('frame_prefix', '', "prefix of the robot's frame ids (e.g. r1/)"),
    ('robot_overlays', '', 'comma-separated robot-file overlays (partial robot.yaml)'),
    ('use_sim_time', 'false', 'follow /clock (true with the simulator)'),
)


def has_package(name: str) -> bool:
    """Return whether ``name`` is installed (ament index)."""
    try:
        get_package_share_directory(name)
    except PackageNotFoundError:
        return False
    return True


def _nodes(context: LaunchContext) -> list:
    value = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    overlays = [p for p in value['robot_overlays'].split(',') if p]
    sim_time = value['use_sim_time'].lower() in ('true', '1')
    common = {'frame_prefix': value['frame_prefix'], 'use_sim_time': sim_time}
    ns = value['namespace']
    if has_package('robot_state_publisher'):
        urdf = load_description(overlays=overlays).urdf
        state = Node(package='robot_state_publisher', executable='robot_state_publisher',
                     namespace=ns, parameters=[{'robot_description': urdf, **common}],
                     output='screen')
        note = 'robot_state_publisher'
    else:
        state = Node(package='trident_description', executable='state_publisher', namespace=ns,
                     parameters=[{'robot_overlays': overlays or [''], **common}],
                     output='screen')
        note = 'trident_description state_publisher (no robot_state_publisher installed)'
    viz = Node(package='trident_description', executable='visualizer', namespace=ns,
               parameters=[common], output='screen')
    return [LogInfo(msg=f'robot description and TF from {note}'), state, viz]


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments; start the state publisher and the visualizer."""
    return LaunchDescription([
        *access_entities(),  # LOCALHOST unless discovery_range / static_peers say otherwise
        *(DeclareLaunchArgument(n, default_value=d, description=t) for n, d, t in ARGUMENTS),
        OpaqueFunction(function=_nodes),
    ])
