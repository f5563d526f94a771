<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_common_ros</name>
  <version>0.1.0</version>
  <description>QoS profiles, the shutdown pattern, message conversions, GIL-free publishing and service calls that survive a lost reply, for the Trident stack (rclpy).</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>trident_common</depend>
  <depend>trident_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>rcl_interfaces</depend>
  <depend>std_msgs</depend>
  <!-- gil_free.py calls rcl_publish_serialized_message and rcutils' error state via ctypes -->
  <exec_depend>rcl</exec_depend>
  <exec_depend>rcutils</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- launch_access.py: the access arguments of the launch files (apt ROS has launch) -->
  <exec_depend>launch</exec_depend>

  <test_depend>geometry_msgs</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-rerunfailures</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
