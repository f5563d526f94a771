# trident_sim sim_node defaults (SI units; angles in rad, degrees only in these comments).
# The robot itself (masses, lengths, drag, motor) comes from robot.yaml via params_file/motor.
trident_sim:
  ros__parameters:
    params_file: ''                # robot YAML; '' = packaged robot.yaml
    motor: '75:1'                  # motor preset: 50:1, 75:1, 100:1 (Pololu HP 6 V)
    kp: 1.0                        # [N*m/rad], MODEL.md
    kd: 0.1                        # [N*m*s/rad], MODEL.md
    slip: 0.005                    # [m] slip at each re-attachment (robot ~5 mm, MODEL.md)
    drag: true                     # wall Coulomb drag C_x, C_y per link
    telemetry_rate: 200.0          # [Hz] JointState + MotorState, 1..1000 (contracts.md)
    real_time_factor: 1.0          # sim s per wall s; 0 = as fast as possible (+ /clock)
    publish_clock: false           # /clock + sim-time stamps also at real time
    start_head: [0.0, 0.0]         # [m] head position in the wall frame
    start_theta1: -1.5707963267948966  # [rad] link-1 angle (-90 deg = hanging)
    start_gamma: [0.0, 0.0]        # [rad] joint angles (straight)
    wall_tilt: 0.3490658503988659  # [rad] 20 deg from vertical, MODEL.md
    wall_origin: [0.0, 0.0, 0.0]   # [m] wall origin in the mocap world frame
    marker_noise: 0.0              # [m] std per axis
    marker_latency: 0.0            # [s] capture to publication
    marker_drop_rate: 0.0          # [-] probability of a lost frame
    marker_dropout_period: 0.0     # [s] the head cluster is lost every period (0 = never) ...
    marker_dropout_duration: 0.0   # [s] ... for this long
    marker_occlusion_rate: 0.0     # [-] probability per marker and frame
    random_seed: 0                 # marker noise / drop / occlusion seed
