<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_emulator</name>
  <version>0.1.0</version>
  <description>teensy_emulator: the Teensy firmware core (C++, loaded through its C ABI) on a pseudo-terminal, driving the trident_sim plant, with fault injection and a Vicon stand-in.</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- setup.py builds firmware/trident_teensy's libtrident_fw.so with make and g++ -->
  <buildtool_depend>make</buildtool_depend>
  <build_depend>gcc</build_depend>
  <depend>rclpy</depend>
  <depend>trident_msgs</depend>
  <depend>trident_common</depend>
  <depend>trident_common_ros</depend>
  <depend>trident_driver</depend>
  <depend>trident_sim</depend>
  <exec_depend>ament_index_python</exec_depend>
  <test_depend>diagnostic_msgs</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>lifecycle_msgs</test_depend>
  <test_depend>rcl_interfaces</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>std_srvs</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-numpy</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-rerunfailures</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
