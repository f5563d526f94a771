# Trident Climber as built (MODEL.md, from Van Stratum, Shoele and Clark, "Pacific Lamprey
# Inspired Climbing"). SI units; degrees appear only in comments.
# Loaded by trident_sim.params.load_params(); a test checks these equal the RobotParams defaults.
robot:
  L: 0.182            # [m] link length (182 mm), MODEL.md
  m: 0.054            # [kg] mass per link, MODEL.md
  alpha: 0.3490658503988659   # [rad] wall tilt from vertical (20 deg), MODEL.md
  c_x: 0.08           # [N] lateral Coulomb drag per link, MODEL.md
  c_y: 0.45           # [N] vertical Coulomb drag per link (microspine release), MODEL.md
  k_isf: 2.0          # [-] inertia scale factor for gearbox reflected inertia, MODEL.md
  g: 9.81             # [m/s^2] MODEL.md
  v_supply: 11.0      # [V] 3S LiPo supply, MODEL.md
  v_motor: 6.0        # [V] motor spec voltage, MODEL.md
  kp: 1.0             # [N*m/rad] PD gain, MODEL.md
  kd: 0.1             # [N*m*s/rad] PD gain, MODEL.md
  v_eps: 1.0e-4       # [m/s] drag regularisation tanh(v/v_eps), MODEL.md
  slip: 0.0           # [m] slip at re-attachment; 0 for single jumps (robot ~5 mm), MODEL.md
  joint_limit: 1.5707963267948966   # [rad] +-90 deg hardware joint range, MODEL.md
  joint_stop: spring_damper   # stop at +-joint_limit; 'none' = no stop, docs/joint_stops_and_slip.md
  stop_stiffness: 100.0       # [N*m/rad] ~1 deg deep at impact, docs/joint_stops_and_slip.md
  stop_damping: 0.1           # [N*m*s/rad] restitution ~0.45, docs/joint_stops_and_slip.md
  slip_min_rise: 1.0e-3       # [m] hops rising less keep the spines engaged (no slip), same doc

# Motor presets (Pololu HP micro metal gearmotors at 6 V), applied by load_params(motor=...).
# k_t is joint side: tau_stall / stall current, stall current 1.6 A (Pololu HP 6 V datasheet).
motors:
  '50:1':
    omega_nl: 65.44984694978736    # [rad/s] ~625 RPM, MODEL.md
    tau_stall: 0.10                # [N*m] 0.09-0.11 in MODEL.md, midpoint
    k_t: 0.0625                    # [N*m/A] 0.10 / 1.6
  '75:1':
    omega_nl: 42.93509959906051    # [rad/s] 410 RPM, Pololu part 2361, MODEL.md
    tau_stall: 0.127               # [N*m] MODEL.md
    k_t: 0.079375                  # [N*m/A] 0.127 / 1.6
  '100:1':
    omega_nl: 33.510321638291124   # [rad/s] ~320 RPM, MODEL.md
    tau_stall: 0.19                # [N*m] 0.17-0.21 in MODEL.md, midpoint
    k_t: 0.11875                   # [N*m/A] 0.19 / 1.6
