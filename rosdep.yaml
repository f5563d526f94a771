# rosdep keys the Trident packages use that rosdep's own lists may not define (pip-only Python
# packages and pytest plugins). Register this file once, then rosdep resolves them:
#
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-trident.list
#   rosdep update
#   rosdep install --from-paths src --ignore-src -y
#
# Keys rosdep already defines (listed earlier in sources.list.d) take precedence.
python3-rosbags-pip:
  ubuntu:
    pip:
      packages: [rosbags]
python3-mcap-pip:
  ubuntu:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
python3-pyarrow-pip:
  ubuntu:
    pip:
      packages: [pyarrow]
python3-bokeh-pip:
  ubuntu:
    pip:
      packages: [bokeh]
python3-pytest-timeout:
  ubuntu:
    apt:
      packages: [python3-pytest-timeout]
python3-pytest-rerunfailures:
  ubuntu:
    apt:
      packages: [python3-pytest-rerunfailures]
python3-pytest-xdist:
  ubuntu:
    apt:
      packages: [python3-pytest-xdist]
python3-pytransform3d-pip:
  ubuntu:
    pip:
      packages: [pytransform3d]
python3-cobs:
  ubuntu:
    apt:
      packages: [python3-cobs]
