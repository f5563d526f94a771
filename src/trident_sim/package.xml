<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_sim</name>
  <version>0.1.0</version>
  <description>Hybrid stance/flight model of Trident Climber, the simulation node and the paper studies.</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>trident_msgs</depend>
  <depend>trident_common</depend>
  <depend>trident_description</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>std_srvs</depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <depend>trident_common_ros</depend>
  <depend>rcl_interfaces</depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- Study results as Parquet (Ubuntu 24.04 has no python3-pyarrow: rosdep's pip key) -->
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <!-- Optional: studies on a Dask cluster (the cluster option of sweep, optimize, uncertainty) -->
  <exec_depend>python3-distributed</exec_depend>
  <!-- the Dask dashboard (without it the studies say the dashboard is off) -->
  <exec_depend>python3-bokeh-pip</exec_depend>
  <!-- reading study results as data frames (pandas.read_parquet, the README's example) -->
  <exec_depend>python3-pandas</exec_depend>
  <!-- rosbags (PyPI only, pinned in env/requirements-py.txt): calibrate reads bags -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>python3-psutil</test_depend>
  <!-- the URDF read by an independent parser (pip: pytransform3d) -->
  <test_depend>python3-pytransform3d-pip</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-rerunfailures</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
