<?xml version="1.0"?>
<!-- A test robot written for tdcsym (CC0): revolute, prismatic, revolute, with a fixed tool link and a
     joint axis off the coordinate axes; every inertia full (off-diagonal terms) and its frame rotated. -->
<robot name="rpr_arm">
  <link name="base"/>
  <link name="turret">
    <inertial>
      <origin xyz="0.01 -0.02 0.15" rpy="0.1 0.2 0.3"/>
      <mass value="4.0"/>
      <inertia ixx="0.05" ixy="0.001" ixz="-0.002" iyy="0.04" iyz="0.003" izz="0.02"/>
    </inertial>
  </link>
  <link name="slider">
    <inertial>
      <origin xyz="0.2 0.01 0.0" rpy="0 0.5 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.002" ixy="0.0" ixz="0.0001" iyy="0.03" iyz="0.0" izz="0.03"/>
    </inertial>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0.05 0.0 0.02" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.001" ixy="0.0" ixz="0.0" iyy="0.002" iyz="0.0" izz="0.0015"/>
    </inertial>
  </link>
  <link name="tool"/>
  <joint name="yaw" type="revolute">
    <parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="80" velocity="2"/>
    <dynamics damping="0.2" friction="0.1"/>
  </joint>
  <joint name="reach" type="prismatic">
    <parent link="turret"/><child link="slider"/>
    <origin xyz="0.05 0 0.3" rpy="0 -0.3 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.5" effort="200" velocity="0.5"/>
  </joint>
  <joint name="twist" type="revolute">
    <parent link="slider"/><child link="wrist"/>
    <origin xyz="0.4 0 0" rpy="0.2 0 0"/>
    <axis xyz="0 0.6 0.8"/>
    <limit lower="-2" upper="2" effort="20" velocity="3"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="wrist"/><child link="tool"/>
    <origin xyz="0.12 0.0 0.03" rpy="0 0 1.0"/>
  </joint>
</robot>
