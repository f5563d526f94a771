<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_common</name>
  <version>0.1.0</version>
  <description>Shared names, frames, pulse limits, the robot-file loader and the Vicon Nexus CSV reader of the Trident stack (pure Python, no rclpy).</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- finds the installed robot file; without it the source tree's is used -->
  <exec_depend>ament_index_python</exec_depend>
  <!-- trident_common.robot reads trident_description's robot file (config/robot.yaml,
       wall.yaml), but trident_description's nodes use trident_common, so declaring it here
       would be a cycle: every package that uses trident_common declares trident_description. -->

  <test_depend>python3-pytest</test_depend>
  <!-- test_cdr.py: the hand-written CDR against rclpy's own serialisation -->
  <test_depend>rclpy</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>trident_msgs</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-pytest-rerunfailures</test_depend>
  <test_depend>python3-pytest-xdist</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
