<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_tests</name>
  <version>0.1.0</version>
  <description>The end-to-end tests of the Trident stack (bringup, steering, recording, replay,
    the demo), as a test-only package so that colcon test runs them.</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <test_depend>trident_bringup</test_depend>
  <test_depend>trident_common</test_depend>
  <test_depend>trident_driver</test_depend>
  <test_depend>trident_gait</test_depend>
  <test_depend>trident_mocap</test_depend>
  <test_depend>trident_sim</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-psutil</test_depend>
  <test_depend>python3-yaml</test_depend>
  <!-- pip only (mcap-ros2-support), the independent bag reader -->
  <test_depend>python3-mcap-ros2-support-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
