<?xml version="1.0"?>
<!-- A test robot written for tdcsym (CC0): one base, two one-joint arms; a chain that really branches. -->
<robot name="two_arms">
  <link name="base"/>
  <link name="left">
    <inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="right">
    <inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <joint name="left_joint" type="revolute">
    <parent link="base"/><child link="left"/><origin xyz="0 0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
  <joint name="right_joint" type="revolute">
    <parent link="base"/><child link="right"/><origin xyz="0 -0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/>
  </joint>
</robot>
