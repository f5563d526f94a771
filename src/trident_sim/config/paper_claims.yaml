# The numeric claims of the Trident Climber paper (Van Stratum, Shoele and Clark, "Pacific
# Lamprey Inspired Climbing"), written once: `reproduce` and the paper_fit table read them from
# here. Each value carries its place in the paper, and whether it is an experiment on the robot
# or a result of the paper's own model. Pulse parameters at the human edge: degrees, deg/s;
# `rate` [Hz] is the pulse rate of continuous climbing (the rest fills the period).
#
# sd: the paper's error bar where it prints one. Where it prints none, `sd_assumed` is the
# spread this project assumes for the fit, stated in `note`.
claims:
  - id: apex_rise_peak
    what: peak apex rise of a single jump, robot
    metric: apex_dy
    value: 0.047
    unit: m
    sd: 0.005
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rest: 0.3}
    kind: experiment
    place: 'paper, Results: experimental parameter variation, the peak (47 +- 5 mm; its own model gives about 3 mm more)'
    role: fit
  - id: net_rise_vertical_step
    what: net rise of one vertical step, robot
    metric: net_dy
    value: 0.041
    unit: m
    sd_assumed: 0.005
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rest: 0.3}
    kind: experiment
    place: 'paper, Results: peak net step 4.1 cm (the apex less a slip of about 5 mm)'
    note: no error bar printed; the apex's 5 mm assumed
    role: fit
  - id: efficiency_peak
    what: efficiency at the peak (apex rise over signed motor work), robot
    metric: efficiency
    value: 0.14
    unit: '-'
    sd_assumed: 0.02
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rest: 0.3}
    kind: experiment
    place: 'paper, Results: efficiency at the peak, 14 % (current sensor and encoders)'
    note: 'no error bar printed; 2 percentage points assumed. Held out: with the apex fitted no physical drag, slip or damping meets it (docs/model.md#profiles)'
    role: predict
  - id: climb_speed_1_3hz
    what: vertical climbing speed at 1.3 Hz, robot
    metric: climb_speed
    value: 0.048
    unit: m/s
    sd_assumed: 0.005
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rate: 1.3}
    kind: experiment
    place: 'paper, Results: continuous climbing, 4.8 cm/s at 1.3 Hz'
    note: held out of the fit (predicted); omega_E 500 deg/s as at the peak
    role: predict
  - id: specific_resistance_vertical
    what: specific resistance of vertical climbing (net efficiency 12 %), robot
    metric: climb_specific_resistance
    value: 8.3
    unit: '-'
    sd_assumed: 1.0
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rate: 1.3}
    kind: experiment
    place: 'paper, Results: specific resistance 8.3 vertical (net efficiency 12 %)'
    note: held out of the fit (predicted)
    role: predict
  - id: lateral_speed
    what: lateral traverse speed, robot
    metric: lateral_speed
    value: 0.09
    unit: m/s
    sd_assumed: 0.01
    pulse: {gamma_max: 50, omega_c: 2000, omega_e: 900, rate: 1.3}
    kind: experiment
    place: 'paper, Results: lateral traverse at 9 cm/s'
    note: held out of the fit (predicted); the pulse rate is not printed, 1.3 Hz (the vertical one) assumed
    role: predict
  - id: net_progress_50deg
    what: net vertical progress of alternating pulses at gamma_max 50 deg, robot
    metric: climb_speed
    value: 0.0
    unit: m/s
    sd_assumed: 0.01
    pulse: {gamma_max: 50, omega_c: 1000, omega_e: 500, rate: 1.3}
    kind: experiment
    place: 'paper, Results: about 50 deg gives negligible net vertical progress (reattachment costs 5-10 mm)'
    note: '"negligible": met when below 1 cm/s at 1.3 Hz, i.e. under 8 mm per pulse'
    role: predict
  - id: lateral_underprediction
    what: lateral displacement of a lateral jump (its size at the apex), robot less the paper's model
    metric: apex_dx
    value: 0.0125
    unit: m
    sd_assumed: 0.0025
    pulse: {gamma_max: 50, omega_c: 2000, omega_e: 900, rest: 0.3}
    kind: relative
    place: 'paper, Results: its model under-predicts the lateral displacement by 10-15 mm'
    note: 'the range as 12.5 +- 2.5 mm; the pulse is not printed, the lateral regime (50 deg, 2000/900 deg/s) assumed. A profile standing for the robot gives its |apex dx| less the printed model''s (the paper''s model), so printed is 0 by definition'
    role: predict
  - id: model_peak_apex
    what: peak apex rise of the parameter variation (880 points, drag, omega_E 500 deg/s)
    metric: peak_apex_dy
    value: 0.050
    unit: m
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rest: 0.0}
    kind: sweep
    place: 'paper, Results: its model gives about 3 mm more than the experiments'' 47 mm peak'
    role: model
  - id: model_peak_gamma
    what: gamma_max of that peak
    metric: peak_gamma_max
    value: 1.5707963267948966
    unit: rad
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rest: 0.0}
    kind: sweep
    place: 'paper, Results: the peak at gamma_max 90 deg'
    role: model
  - id: model_peak_omega
    what: omega_C of that peak
    metric: peak_omega_c
    value: 17.453292519943297
    unit: rad/s
    pulse: {gamma_max: 90, omega_c: 1000, omega_e: 500, rest: 0.0}
    kind: sweep
    place: 'paper, Results: the peak at omega_C about 1000 deg/s'
    role: model
  - id: design_optimum_50
    what: drag-free apex rise of the 50:1 design vector
    metric: apex_dy
    value: 0.055
    unit: m
    pulse: {gamma_max: 125, omega_c: 718, omega_e: 682, rest: 0.3}
    design: {motor: '50:1', L: 0.089, kp: 1.6, kd: 0.02}
    kind: model
    place: 'paper, table "Design vectors": 50:1 optimum, 55 mm'
    role: model
  - id: design_optimum_75
    what: drag-free apex rise of the 75:1 design vector
    metric: apex_dy
    value: 0.122
    unit: m
    pulse: {gamma_max: 140, omega_c: 1580, omega_e: 900, rest: 0.3}
    design: {motor: '75:1', L: 0.182, kp: 1.0, kd: 0.1}
    kind: model
    place: 'paper, table "Design vectors": 75:1 optimum, 122 mm'
    role: model
  - id: design_optimum_100
    what: drag-free apex rise of the 100:1 design vector
    metric: apex_dy
    value: 0.093
    unit: m
    pulse: {gamma_max: 132, omega_c: 1324, omega_e: 718, rest: 0.3}
    design: {motor: '100:1', L: 0.141, kp: 1.1, kd: 0.05}
    kind: model
    place: 'paper, table "Design vectors": 100:1 optimum, 93 mm'
    role: model
  - id: reoptimised_50
    what: drag-free apex rise of the 50:1 design re-optimised in this model (optimize, from the paper's vector)
    metric: apex_dy
    value: 0.055
    unit: m
    pulse: {gamma_max: 125, omega_c: 718, omega_e: 682, rest: 0.3}
    design: {motor: '50:1'}
    kind: optimum
    place: 'paper, table "Design vectors": 50:1 optimum, 55 mm'
    note: 'Nelder-Mead over L, gamma_max, omega_C, omega_E, Kp, Kd within optimize''s bounds, 300 jumps from the paper''s vector'
    role: model
  - id: reoptimised_75
    what: drag-free apex rise of the 75:1 design re-optimised in this model (optimize, from the paper's vector)
    metric: apex_dy
    value: 0.122
    unit: m
    pulse: {gamma_max: 140, omega_c: 1580, omega_e: 900, rest: 0.3}
    design: {motor: '75:1'}
    kind: optimum
    place: 'paper, table "Design vectors": 75:1 optimum, 122 mm'
    note: 'Nelder-Mead over L, gamma_max, omega_C, omega_E, Kp, Kd within optimize''s bounds, 300 jumps from the paper''s vector'
    role: model
  - id: reoptimised_100
    what: drag-free apex rise of the 100:1 design re-optimised in this model (optimize, from the paper's vector)
    metric: apex_dy
    value: 0.093
    unit: m
    pulse: {gamma_max: 132, omega_c: 1324, omega_e: 718, rest: 0.3}
    design: {motor: '100:1'}
    kind: optimum
    place: 'paper, table "Design vectors": 100:1 optimum, 93 mm'
    note: 'Nelder-Mead over L, gamma_max, omega_C, omega_E, Kp, Kd within optimize''s bounds, 300 jumps from the paper''s vector'
    role: model
