# The climbing wall and where it stands in the motion-capture world (read by
# trident_common.robot together with robot.yaml). Sim markers, mocap, the emulator's Vicon
# stand-in and the static TF all take the wall from here. Same leaf format as robot.yaml.

wall:
  tilt:                     # from vertical, 20 deg
    {value: 0.3490658503988659, unit: rad, source: 'paper: wall tilted 20 deg from vertical'}
  yaw:                      # wall +x from world +x about world z, 0 deg
    {value: 0.0, unit: rad, source: 'lab convention: mocap world x set along the wall; calibrate_wall measures it'}
  origin:                   # wall-frame origin in the mocap world frame (x, y, z)
    {value: [0.0, 0.0, 0.0], unit: m, source: 'lab convention: mocap world origin set at the wall origin; measure and overlay for another set-up'}

gravity:
  {value: 9.81, unit: m/s^2, source: 'standard gravity, rounded'}
