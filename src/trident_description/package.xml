<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>trident_description</name>
  <version>0.1.0</version>
  <description>Trident Climber's robot file (link, motor, encoder, control constants with their sources) and the wall it climbs.</description>
  <maintainer email="trident@example.com">Trident maintainers</maintainer>
  <license>Apache-2.0</license>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
