# Defaults of trident_mocap/mocap_node (SI units; the same values are declared in the node).
# wall_tilt, wall_yaw, wall_origin, total_mass and k_t default to trident_description's
# robot.yaml and wall.yaml (the installed motor's k_T), or to wall_file's wall (a calibrate_wall
# output); set them here only to override.
mocap_node:
  ros__parameters:
    input_type: markers          # markers (MarkerSet) | pose (PoseStamped) | transform (TransformStamped)
    input_topic: ''              # '' = /trident/mocap/markers, /vrpn_mocap/trident/pose or /vicon/trident/trident
    use_telemetry: true          # motor work from /trident/telemetry_batch
    process_rate: 20.0           # [Hz] head-pose processing timer and head-pose batches
    metrics_rate: 10.0           # [Hz] jump detection timer
    expected_rate: 100.0         # [Hz] Vicon frame rate
    units: m                     # m or mm
    frame_prefix: ''             # this robot's frame ids prefix, e.g. 'r1/' (wall -> r1/head)
    head_markers: [head1, head2, head3, head4]
    heading_markers: [head1, head2]  # front, back
    head_offset: [0.0, 0.0, 0.0] # [m] along, across, out of wall
    max_gap: 10                  # [frames] longest gap interpolated (0.1 s)
    min_markers: 3               # head markers needed to fit the head when some are occluded
    gear_ratio: 1.0              # 1: k_t already joint-side
    power_source: auto           # auto | current | torque
    hold_frames: 3
    hold_tolerance: 0.001        # [m] 1 mm
    min_jump: 0.003              # [m] 3 mm
    settle_time: 0.3             # [s]
    vertical_threshold: 0.001    # [m]
    max_gap_frames: 10
