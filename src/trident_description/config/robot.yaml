# Trident Climber as built: the one file of robot constants (read by trident_common.robot).
#
# SI units on every value; degrees and RPM appear only in these comments and in sources.
# Each leaf is {value, unit, source}; a test refuses a leaf whose source is empty. "Paper" is
# Van Stratum, Shoele and Clark, "Pacific Lamprey Inspired Climbing" (the Trident Climber).
# Overlays (e.g. a calibration) repeat only what they change, see trident_common.robot.
# The wall and gravity live in wall.yaml next to this file.

link:                       # three identical links: 1 head, 2 middle, 3 tail
  length:
    {value: 0.182, unit: m, source: 'paper: robot as built, L = 182 mm'}
  mass:
    {value: 0.054, unit: kg, source: 'paper: 0.054 kg per link (robot 0.162 kg)'}
  com:                      # fraction of the length from the proximal end (0.5 = mid-length)
    {value: 0.5, unit: '-', source: 'paper: centre of mass at mid-length of each link'}
  inertia_scale:            # k_isf in I = k_isf m L^2 / 12
    {value: 2.0, unit: '-', source: 'paper: k_isf = 2 for the reflected inertia of the gearbox'}

markers:                    # Vicon head markers, rigid on link 1 around the head point P1
  along:                    # head1 / head2 at +- this along link 1 (+ toward its distal end)
    {value: 0.02, unit: m, source: 'marker layout as glued (docs/contract.md#markers)'}
  across:                   # head3 / head4 at +- this across link 1, in the wall plane
    {value: 0.02, unit: m, source: 'marker layout as glued (docs/contract.md#markers)'}
  height:                   # all four this far out of the wall
    {value: 0.015, unit: m, source: 'marker layout as glued (docs/contract.md#markers)'}

joint:
  limit:                    # +-90 deg from straight, both joints
    {value: 1.5707963267948966, unit: rad, source: 'paper: hardware range +-90 deg per joint'}
  trip_margin:              # 5 deg: the firmware disables the motors beyond +-95 deg
    {value: 0.08726646259971647, unit: rad, source: 'safety choice: above the 91.4 deg worst overshoot into the stops (docs/protocol.md#firmware)'}
  stop:                     # one-sided spring-damper at +-limit (docs/joint_stops_and_slip.md)
    model:                  # 'none' reproduces the model without stops bit for bit
      {value: spring_damper, unit: '-', source: 'model choice: the printed links collide at +-90 deg (docs/joint_stops_and_slip.md)'}
    stiffness:              # ~1 deg deep at impact
      {value: 100.0, unit: N*m/rad, source: 'model choice: ~1 deg penetration, stable plant step (docs/joint_stops_and_slip.md)'}
    damping:                # coefficient of restitution ~0.45
      {value: 0.1, unit: N*m*s/rad, source: 'model choice: restitution ~0.45 (docs/joint_stops_and_slip.md)'}

drag:                       # Coulomb drag of the wall on each link, at its CoM
  lateral:
    {value: 0.08, unit: N, source: 'paper: C_x = 0.08 N per link'}
  vertical:
    {value: 0.45, unit: N, source: 'paper: C_y = 0.45 N per link, the microspine release cost'}
  velocity_epsilon:         # sgn(v) is regularised as tanh(v / velocity_epsilon)
    {value: 1.0e-4, unit: m/s, source: 'model choice (docs/model.md): changes a jump < 0.02 mm'}

contact:
  slip:                     # slip down the wall at each re-attachment
    {value: 0.0, unit: m, source: 'model default for single jumps; the robot slips ~5 mm (paper)'}
  slip_min_rise:            # a hop rising less keeps the spines hooked: no slip charged
    {value: 1.0e-3, unit: m, source: 'model choice: micro-hops rise 0.01-0.04 mm, jumps 5-90 mm (docs/joint_stops_and_slip.md)'}

supply:
  voltage:                  # 3S LiPo
    {value: 11.0, unit: V, source: 'paper: 11 V supply from a 3S LiPo'}
  low_voltage:              # 3.5 V per cell: charge the battery (the doctor fails below)
    {value: 10.5, unit: V, source: 'LiPo practice: 3.5 V per cell of a 3S pack at rest, charge'}
  cutoff_voltage:           # 3.0 V per cell: the firmware trips UNDERVOLTAGE below it
    {value: 9.0, unit: V, source: 'LiPo practice: 3.0 V per cell of a 3S pack, discharging further damages it'}
  full_voltage:             # 4.2 V per cell
    {value: 12.6, unit: V, source: 'LiPo practice: 4.2 V per cell of a 3S pack, fully charged'}

encoder:
  counts_per_motor_rev:     # quadrature, all edges of both channels, on the motor shaft
    {value: 12.0, unit: counts/rev, source: 'Pololu magnetic encoder for micro metal gearmotors: 12 CPR'}

motor:                      # Pololu HP 6 V micro metal gearmotors, values at the spec voltage
  installed:
    {value: '75:1', unit: '-', source: 'paper: the robot as built uses the 75:1 HP motor'}
  spec_voltage:
    {value: 6.0, unit: V, source: 'Pololu HP 6 V micro metal gearmotor datasheet'}
  presets:
    '50:1':
      gear_ratio:
        {value: 51.45, unit: '-', source: 'Pololu 50:1 micro metal gearbox, exact ratio 51.45:1'}
      no_load_speed:        # ~625 RPM
        {value: 65.44984694978736, unit: rad/s, source: 'paper: about 625 RPM at 6 V'}
      stall_torque:         # midpoint of 0.09-0.11 N*m
        {value: 0.10, unit: N*m, source: 'paper: about 0.09-0.11 N*m at 6 V, midpoint'}
      stall_current:
        {value: 1.6, unit: A, source: 'Pololu HP 6 V datasheet: 1.6 A stall for every ratio'}
    '75:1':
      gear_ratio:
        {value: 75.81, unit: '-', source: 'Pololu part 2361 (75:1 HP 6 V), exact ratio 75.81:1'}
      no_load_speed:        # 410 RPM
        {value: 42.93509959906051, unit: rad/s, source: 'paper and Pololu part 2361: 410 RPM at 6 V'}
      stall_torque:
        {value: 0.127, unit: N*m, source: 'paper and Pololu part 2361: 0.127 N*m at 6 V'}
      stall_current:
        {value: 1.6, unit: A, source: 'Pololu HP 6 V datasheet: 1.6 A stall for every ratio'}
    '100:1':
      gear_ratio:
        {value: 100.37, unit: '-', source: 'Pololu 100:1 micro metal gearbox, exact ratio 100.37:1'}
      no_load_speed:        # ~320 RPM
        {value: 33.510321638291124, unit: rad/s, source: 'paper: about 320 RPM at 6 V'}
      stall_torque:         # midpoint of 0.17-0.21 N*m
        {value: 0.19, unit: N*m, source: 'paper: about 0.17-0.21 N*m at 6 V, midpoint'}
      stall_current:
        {value: 1.6, unit: A, source: 'Pololu HP 6 V datasheet: 1.6 A stall for every ratio'}

control:
  kp:
    {value: 1.0, unit: N*m/rad, source: 'paper: PD gains of the 75:1 design optimum'}
  kd:
    {value: 0.1, unit: N*m*s/rad, source: 'paper: PD gains of the 75:1 design optimum'}
  watchdog_timeout:         # firmware disables the motors after this long without a host packet
    {value: 0.25, unit: s, source: 'design choice: 2.5 host heartbeats (0.1 s) may be lost'}
