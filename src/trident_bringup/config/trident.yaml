# Bringup-level parameters of the Trident node set (SI units; degrees only in comments).
# Loaded after each package's own config/*.yaml, so a value here overrides the package default.
# Node names (= executable names): sim_node (sim backend), driver_node (robot/emulator),
# mocap_node, gait_node. The robot itself (motor, masses, gains) is trident_description's.
# backend, port, real_time_factor, telemetry_rate and use_sim_time come from the launch
# arguments (trident_bringup.description), not from this file.
sim_node:
  ros__parameters:
    slip: 0.005                # [m] head slip at each re-attachment (the robot slips ~5 mm)
    start_head: [0.0, 0.0]     # [m] wall frame
driver_node:
  ros__parameters:
    link_timeout: 0.5          # [s] without a valid frame -> link lost
mocap_node:
  ros__parameters:
    input_type: markers        # the sim publishes /trident/mocap/markers like the Vicon bridge
gait_node:
  ros__parameters:
    tolerance: 0.05            # [m] default steering tolerance (gait_node's own default)
    obstacle_margin: 0.02      # [m] head clearance from obstacles
