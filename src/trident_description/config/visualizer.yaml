# Defaults of visualizer (as declared in the node; bringup loads this file first).
visualizer:
  ros__parameters:
    rate: 5.0                      # [Hz] MarkerArray rate
    trail_length: 2000             # head trail points kept
    frame_prefix: ''               # this robot's frame prefix, also its marker namespace prefix
