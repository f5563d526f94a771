"""Every topic, service, action, joint and frame name shared by the Trident backends and tools.

Names are relative, so every node's endpoints follow its namespace (``bringup --namespace r1``
puts the robot on ``/r1/joint_states``, ``/r1/trident/steer``, ...). Global by convention stay
absolute: ``/tf``, ``/tf_static`` (tf2: robots are told apart by ``frame_prefix``), ``/clock``
(a namespaced bringup remaps it to ``/NS/clock``: one sim per robot), and the external mocap
bridges' default inputs. Bags and the ROS graph hold absolute names:
compare through :func:`absolute`.
"""
from __future__ import annotations

import re

# Topics
JOINT_STATES = 'joint_states'
GAIT_PULSE = 'trident/gait_pulse'
PULSE_STATUS = 'trident/pulse_status'
MOTOR_STATE = 'trident/motor_state'
# The backend's enabled / estop / ready state, latched, on change and as a heartbeat
BACKEND_STATE = 'trident/backend_state'
# Batches of the same samples for consumers that need each one but not a wake-up per sample
# (docs/contract.md#batches): telemetry from the backends, head poses from mocap_node.
TELEMETRY_BATCH = 'trident/telemetry_batch'
MOCAP_MARKERS = 'trident/mocap/markers'
# Default rigid-body inputs of trident_mocap: vrpn_mocap (PoseStamped) and vicon_bridge
# (TransformStamped, /vicon/<subject>/<segment>) for a tracker or subject named 'trident'.
MOCAP_POSE = '/vrpn_mocap/trident/pose'
MOCAP_TRANSFORM = '/vicon/trident/trident'
HEAD_POSE = 'trident/head_pose'
HEAD_POSE_BATCH = 'trident/head_pose_batch'
JUMP_METRICS = 'trident/jump_metrics'
GAIT_STATE = 'trident/gait_state'
DIAGNOSTICS = 'diagnostics'
CLOCK = '/clock'
# Robot model and frames (robot_state_publisher's names) and what RViz / Foxglove draw
ROBOT_DESCRIPTION = 'robot_description'
TF = '/tf'
TF_STATIC = '/tf_static'
VISUALIZATION = 'trident/visualization'
STEER_PLAN = 'trident/steer_plan'
# Each backend's latched claim on its namespace (trident_common.claim)
BACKEND_CLAIM = 'trident/backend'

# Services
SET_GAIT = 'trident/set_gait'
ENABLE = 'trident/enable'
ESTOP = 'trident/estop'

# Actions
STEER = 'trident/steer'

# The robot's serial port: the symlink trident_driver's udev rule (udev/49-trident.rules) gives
# the Teensy, the default of every robot launch.
ROBOT_PORT = '/dev/trident'

# Joints (sensor_msgs/JointState.name) and frames
JOINT_NAMES = ('joint1', 'joint2')
FRAME_WALL = 'wall'
FRAME_WORLD = 'world'
FRAME_BASE = 'head'
FRAME_HEAD_TRUTH = 'head_truth'  # the simulator's ground truth of the head frame

# Default head-marker labels published by the sim and expected by the mocap node
HEAD_MARKERS = ('head1', 'head2', 'head3', 'head4')

# What the recorder takes by default
RECORD_PREFIXES = ('trident/',)
RECORD_TOPICS = (JOINT_STATES, DIAGNOSTICS, TF, TF_STATIC, ROBOT_DESCRIPTION)
# ... but not the batches: their samples are in the bag already, one message each
RECORD_EXCLUDED = (TELEMETRY_BATCH, HEAD_POSE_BATCH)


# ROS 2 name rules (design article "Topic and Service name mapping"), for a namespace
_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


class NamespaceError(ValueError):
    """A namespace or name that ROS would refuse; the message names the rule it breaks."""


def check_namespace(namespace: str) -> str:
    """Return ``namespace`` as an absolute namespace (``'' -> '/'``, ``'r1' -> '/r1'``).

    :raises NamespaceError: naming the rule broken: tokens of letters, digits and underscores, not
        starting with a digit, separated by single '/', no trailing '/', no '~' or '{}'.
    """
    if namespace in ('', '/'):
        return '/'
    body = namespace[1:] if namespace.startswith('/') else namespace
    if body.endswith('/'):
        raise NamespaceError(f'namespace {namespace!r}: must not end with /')
    for token in body.split('/'):
        if not token:
            raise NamespaceError(f'namespace {namespace!r}: empty token (// is not allowed)')
        if token[0].isdigit():
            raise NamespaceError(f'namespace {namespace!r}: token {token!r} starts with a digit')
        if _TOKEN.fullmatch(token) is None:
            raise NamespaceError(f'namespace {namespace!r}: token {token!r} may hold only '
                                 'letters, digits and _')
    return '/' + body


def absolute(name: str, namespace: str = '/') -> str:
    """Return ``name`` resolved in ``namespace`` (an absolute name stays as it is)."""
    if name.startswith('/'):
        return name
    ns = check_namespace(namespace)
    return f'{ns.rstrip("/")}/{name}'


def frame_prefix(namespace: str) -> str:
    """Return the frame prefix of a robot in ``namespace`` (``'/r1' -> 'r1/'``, root: '')."""
    ns = check_namespace(namespace)
    return '' if ns == '/' else ns[1:] + '/'
