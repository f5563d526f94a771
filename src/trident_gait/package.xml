<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_gait</name>
  <version>0.1.0</version>
  <description>Feedforward pulse gaits, the SetGait service and goal-directed steering for Trident.</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>trident_msgs</depend>
  <depend>trident_common</depend>
  <depend>trident_description</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>std_srvs</depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <depend>trident_common_ros</depend>
  <depend>action_msgs</depend>
  <depend>rcl_interfaces</depend>
  <depend>trident_sim</depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-rerunfailures</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>
  <!-- make_table runs trident_sim sweep / reads its uncertainty study -->
  <test_depend>trident_sim</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
