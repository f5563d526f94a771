# Defaults of gait_node (SI units; degrees only in these comments).
gait_node:
  ros__parameters:
    omega_e: 15.707963           # [rad/s] = 900 deg/s, 75:1 optimum extension rate (paper)
    rest_time: 0.0               # [s], minimum rest after extension
    pulse_rate: 1.3              # [Hz], the paper's actuation rate; the rest is stretched to it
    custom_gamma_max: 1.047198   # [rad] = 60 deg
    custom_omega_c: 26.179939    # [rad/s] = +1500 deg/s (positive jumps left)
    pulse_timeout_factor: 3.0    # a pulse times out after factor * duration + margin
    pulse_timeout_margin: 1.0    # [s], both in the backend's clock (/clock under use_sim_time)
    settle_time: 0.05            # [s] after DONE, poses stamped this much later are the jump's end
    tolerance: 0.05              # [m], default steering tolerance (a pulse moves 4-9 cm)
    max_pulses: 200              # default steering pulse budget
    obstacle_margin: 0.02        # [m], head clearance from obstacles
    wall_x_min: -1.0             # [m], wall bounds in the wall frame
    wall_x_max: 1.0
    wall_y_min: -1.0
    wall_y_max: 3.0
    mocap_timeout: 0.5           # [s], a head pose older than this (by its stamp) is stale
    mocap_grace: 5.0             # [s] of stale mocap before a steer goal is aborted
    backend_timeout: 1.5         # [s] without a backend state (2 Hz heartbeat): silent, pulses wait
    backend_grace: 5.0           # [s] of a silent backend before the job is aborted
    input_wait: 5.0              # [s], SetGait waits this long for a first motor state
    overshoot_sigmas: 2.0        # no pulse may rise past goal y + tolerance at this many sigma
    planner: shaped              # shaped (pulses shaped from the displacement map) or regimes
    displacement_map: ''         # '' = share/trident_gait/config/displacement_map.yaml
    displacement_table: ''       # '' = share/trident_gait/config/displacement_table.yaml
    model_prior_weight: 3.0      # [jumps], weight of the table prior in the running mean
    model_memory: 20             # [jumps], beyond this the mean turns exponential
    model_prior_sigma: 0.005     # [m], spread of one pulse where the table gives none
    model_source: head_pose      # head_pose (pose delta per pulse) or jump_metrics
    control_rate: 5.0            # [Hz], housekeeping timer (timeouts); pulses go out on events
    state_rate: 2.0              # [Hz], gait_state rate between pulses
