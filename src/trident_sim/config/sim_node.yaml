# trident_sim sim_node defaults (SI units; angles in rad, degrees only in these comments).
# The robot itself (masses, lengths, drag, motor) comes from trident_description's robot.yaml
# (params_file: an overlay onto it). motor, kp, kd and wall_tilt, wall_yaw, wall_origin are not
# repeated: their defaults are the robot file's and wall.yaml's; set them here to override.
sim_node:
  ros__parameters:
    params_file: ''                # robot-file overlay; '' = the packaged robot
    slip: 0.005                    # [m] slip at each re-attachment (robot ~5 mm, docs/model.md)
    drag: true                     # wall Coulomb drag C_x, C_y per link
    telemetry_rate: 200.0          # [Hz] JointState + MotorState, 1..1000 (docs/contract.md)
    real_time_factor: 1.0          # sim s per wall s; 0 = as fast as possible (+ /clock)
    publish_clock: false           # /clock + sim-time stamps also at real time
    start_head: [0.0, 0.0]         # [m] head position in the wall frame
    start_theta1: -1.5707963267948966  # [rad] link-1 angle (-90 deg = hanging)
    start_gamma: [0.0, 0.0]        # [rad] joint angles (straight)
    marker_noise: 0.0              # [m] std per axis
    marker_latency: 0.0            # [s] capture to publication
    marker_drop_rate: 0.0          # [-] probability of a lost frame
    marker_dropout_period: 0.0     # [s] the head cluster is lost every period (0 = never) ...
    marker_dropout_duration: 0.0   # [s] ... for this long
    marker_occlusion_rate: 0.0     # [-] probability per marker and frame
    random_seed: 0                 # marker noise / drop / occlusion seed
    frame_prefix: ''               # this robot's frame ids prefix, e.g. 'r1/' (r1/head_truth)
    backend_token: ''              # claim token (bringup sets its own; '' = make one up)
