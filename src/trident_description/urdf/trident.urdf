<?xml version="1.0"?>
<robot name="trident">
  <!-- Generated from trident_description/config/robot.yaml by `python -m trident_description.generate`; do not edit (a test checks it). -->
  <material name="link">
    <color rgba="0.2 0.4 0.8 1.0" />
  </material>
  <material name="marker">
    <color rgba="0.9 0.9 0.9 1.0" />
  </material>
  <link name="head" />
  <link name="link1">
    <visual>
      <origin xyz="0.091 0.0 0.005" rpy="0.0 0.0 0.0" />
      <geometry>
        <box size="0.182 0.03 0.01" />
      </geometry>
      <material name="link" />
    </visual>
    <inertial>
      <origin xyz="0.091 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.054" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.000298116" iyz="0.0" izz="0.000298116" />
    </inertial>
  </link>
  <link name="link2">
    <visual>
      <origin xyz="0.091 0.0 0.005" rpy="0.0 0.0 0.0" />
      <geometry>
        <box size="0.182 0.03 0.01" />
      </geometry>
      <material name="link" />
    </visual>
    <inertial>
      <origin xyz="0.091 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.054" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.000298116" iyz="0.0" izz="0.000298116" />
    </inertial>
  </link>
  <link name="link3">
    <visual>
      <origin xyz="0.091 0.0 0.005" rpy="0.0 0.0 0.0" />
      <geometry>
        <box size="0.182 0.03 0.01" />
      </geometry>
      <material name="link" />
    </visual>
    <inertial>
      <origin xyz="0.091 0.0 0.0" rpy="0.0 0.0 0.0" />
      <mass value="0.054" />
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.000298116" iyz="0.0" izz="0.000298116" />
    </inertial>
  </link>
  <joint name="head_link1" type="fixed">
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="head" />
    <child link="link1" />
  </joint>
  <joint name="joint1" type="revolute">
    <origin xyz="0.182 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="link1" />
    <child link="link2" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.23283333333333334" velocity="78.71434926494426" />
  </joint>
  <joint name="joint2" type="revolute">
    <origin xyz="0.182 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="link2" />
    <child link="link3" />
    <axis xyz="0.0 0.0 1.0" />
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.23283333333333334" velocity="78.71434926494426" />
  </joint>
  <link name="tail" />
  <joint name="link3_tail" type="fixed">
    <origin xyz="0.182 0.0 0.0" rpy="0.0 0.0 0.0" />
    <parent link="link3" />
    <child link="tail" />
  </joint>
  <link name="head1">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.007" />
      </geometry>
      <material name="marker" />
    </visual>
  </link>
  <joint name="head_head1" type="fixed">
    <origin xyz="0.02 0.0 0.015" rpy="0.0 0.0 0.0" />
    <parent link="head" />
    <child link="head1" />
  </joint>
  <link name="head2">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.007" />
      </geometry>
      <material name="marker" />
    </visual>
  </link>
  <joint name="head_head2" type="fixed">
    <origin xyz="-0.02 0.0 0.015" rpy="0.0 0.0 0.0" />
    <parent link="head" />
    <child link="head2" />
  </joint>
  <link name="head3">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.007" />
      </geometry>
      <material name="marker" />
    </visual>
  </link>
  <joint name="head_head3" type="fixed">
    <origin xyz="0.0 0.02 0.015" rpy="0.0 0.0 0.0" />
    <parent link="head" />
    <child link="head3" />
  </joint>
  <link name="head4">
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0" />
      <geometry>
        <sphere radius="0.007" />
      </geometry>
      <material name="marker" />
    </visual>
  </link>
  <joint name="head_head4" type="fixed">
    <origin xyz="0.0 -0.02 0.015" rpy="0.0 0.0 0.0" />
    <parent link="head" />
    <child link="head4" />
  </joint>
</robot>
