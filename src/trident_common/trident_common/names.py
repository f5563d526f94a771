"""Every topic, service, action, joint and frame name shared by the Trident backends and tools."""
from __future__ import annotations

# Topics
JOINT_STATES = '/joint_states'
GAIT_PULSE = '/trident/gait_pulse'
PULSE_STATUS = '/trident/pulse_status'
MOTOR_STATE = '/trident/motor_state'
MOCAP_MARKERS = '/trident/mocap/markers'
# Default rigid-body inputs of trident_mocap: vrpn_mocap (PoseStamped) and vicon_bridge
# (TransformStamped, /vicon/<subject>/<segment>) for a tracker or subject named 'trident'.
MOCAP_POSE = '/vrpn_mocap/trident/pose'
MOCAP_TRANSFORM = '/vicon/trident/trident'
HEAD_POSE = '/trident/head_pose'
JUMP_METRICS = '/trident/jump_metrics'
GAIT_STATE = '/trident/gait_state'
DIAGNOSTICS = '/diagnostics'
CLOCK = '/clock'
# Robot model and frames (robot_state_publisher's names) and what RViz / Foxglove draw
ROBOT_DESCRIPTION = '/robot_description'
TF = '/tf'
TF_STATIC = '/tf_static'
VISUALIZATION = '/trident/visualization'
STEER_PLAN = '/trident/steer_plan'

# Services
SET_GAIT = '/trident/set_gait'
ENABLE = '/trident/enable'
ESTOP = '/trident/estop'

# Actions
STEER = '/trident/steer'

# Joints (sensor_msgs/JointState.name) and frames
JOINT_NAMES = ('joint1', 'joint2')
FRAME_WALL = 'wall'
FRAME_WORLD = 'world'
FRAME_BASE = 'head'
FRAME_HEAD_TRUTH = 'head_truth'  # the simulator's ground truth of the head frame

# Default head-marker labels published by the sim and expected by the mocap node
HEAD_MARKERS = ('head1', 'head2', 'head3', 'head4')

# What the recorder takes by default
RECORD_PREFIXES = ('/trident/',)
RECORD_TOPICS = (JOINT_STATES, DIAGNOSTICS, TF, TF_STATIC, ROBOT_DESCRIPTION)
