# Defaults of state_publisher (as declared in the node; bringup loads this file first).
state_publisher:
  ros__parameters:
    robot_description: ''          # URDF text; '' = generated from the robot file
    robot_overlays: ['']           # robot-file overlays (partial robot.yaml) when generating
    frame_prefix: ''               # prefix of every frame id of this robot, e.g. 'r1/'
    publish_frequency: 50.0        # [Hz] most /tf messages per second of joint_states stamps
    joint_input: joint_states      # joint_states (as robot_state_publisher) | telemetry_batch
