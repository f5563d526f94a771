# Displacement per pulse, made with trident_sim's sweep (one simulated jump from hanging rest
# per point, drag on, slip 0). Regenerate with:
#   python -m trident_gait.tools.make_table --out src/trident_gait/config/displacement_table.yaml
# gamma_max [rad] (30, 50, 70, 90) deg, omega_c [rad/s] (500, 1000, 1500, 2000, 2500) deg/s,
# positive omega_c = jump left. dx [m]: head lateral displacement at the apex for positive
# omega_c (mirrored for negative); dy [m]: net head rise of the jump.
provisional: false
command: python -m trident_gait.tools.make_table --out src/trident_gait/config/displacement_table.yaml
source: ros2 run trident_sim sweep --gamma-min 30 --gamma-max 90 --gamma-step 20 --omega-min
  500 --omega-max 2500 --omega-step 500 --omega-e 900 --motor 75:1 --no-plots
gamma_max: [0.523599, 0.872665, 1.22173, 1.570796]
omega_c: [8.726646, 17.453293, 26.179939, 34.906585, 43.633231]
dx:
- [-0.021417, -0.031043, -0.024091, -0.012626, -0.005881]
- [-0.035034, -0.054518, -0.05498, -0.03799, -0.023839]
- [-0.050561, -0.073811, -0.07642, -0.062848, -0.044903]
- [-0.064663, -0.074493, -0.06177, -0.076499, -0.060605]
dy:
- [0.007161, 0.009052, 0.005161, 0.001613, 0.000533]
- [0.02004, 0.03047, 0.022755, 0.011683, 0.005249]
- [0.036692, 0.054302, 0.044978, 0.028736, 0.016243]
- [0.057273, 0.084083, 0.085566, 0.046508, 0.030782]
