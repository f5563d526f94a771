<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_description</name>
  <version>0.1.0</version>
  <description>Trident Climber's robot file (link, motor, encoder, control constants with their sources), the wall it climbs, the URDF built from them, robot_description and TF where robot_state_publisher is missing, visualization markers, RViz and Foxglove layouts.</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>rcl_interfaces</depend>
  <exec_depend>ament_index_python</exec_depend>
  <depend>trident_msgs</depend>
  <depend>trident_common</depend>
  <depend>trident_common_ros</depend>
  <!-- view.launch.py: the stock tools where installed (apt), this package's own otherwise -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz2</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>
  <test_depend>python3-numpy</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-rerunfailures</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <!-- an independent URDF parser and kinematics for the tests (pip: pytransform3d) -->
  <test_depend>python3-pytransform3d-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
