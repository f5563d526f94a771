# The paper_fit robot profile (docs/model.md#profiles). Regenerate with
#   ros2 run trident_sim reproduce --fit-profile src/trident_description/config/robot_paper_fit.yaml
# Robot-file overlay: calibrated from the paper's experiments (paper, Results: apex_rise_peak, net_rise_vertical_step; src/trident_sim/config/paper_claims.yaml) on 2026-12-21 (ros2 run trident_sim calibrate).
# Only the fitted values; everything else comes from the packaged robot file.
drag:
  vertical:
    value: 0.8827812019992373
    unit: N
    source: 'calibrated from the paper''s experiments (paper, Results: apex_rise_peak,
      net_rise_vertical_step; src/trident_sim/config/paper_claims.yaml) on 2026-12-21;
      c_y 95% CI 0.620716 .. 1.14485'
contact:
  slip:
    value: 0.00599999995595927
    unit: m
    source: 'calibrated from the paper''s experiments (paper, Results: apex_rise_peak,
      net_rise_vertical_step; src/trident_sim/config/paper_claims.yaml) on 2026-12-21;
      slip 95% CI -0.00785904 .. 0.019859'
