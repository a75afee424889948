<?xml version="1.0"?>
<!-- A generic parallel-jaw gripper authored for GraspLab: 85 mm stroke, two prismatic jaws,
     the right jaw mirrors the left through a mimic joint. Palm frame: +z toward the object. -->
<robot name="parallel_jaw">
  <link name="base">
    <inertial><origin xyz="0 0 -0.03"/><mass value="0.6"/>
      <inertia ixx="6.5e-4" ixy="0" ixz="0" iyy="2.3e-4" iyz="0" izz="7.3e-4"/></inertial>
    <collision><origin xyz="0 0 -0.03"/><geometry><box size="0.12 0.05 0.06"/></geometry></collision>
    <visual><origin xyz="0 0 -0.03"/><geometry><box size="0.12 0.05 0.06"/></geometry></visual>
  </link>
  <link name="left_jaw">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.05"/>
      <inertia ixx="1.6e-5" ixy="0" ixz="0" iyy="1.6e-5" iyz="0" izz="3.0e-6"/></inertial>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.012 0.022 0.06"/></geometry></collision>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.012 0.022 0.06"/></geometry></visual>
  </link>
  <link name="right_jaw">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.05"/>
      <inertia ixx="1.6e-5" ixy="0" ixz="0" iyy="1.6e-5" iyz="0" izz="3.0e-6"/></inertial>
    <collision><origin xyz="0 0 0.03"/><geometry><box size="0.012 0.022 0.06"/></geometry></collision>
    <visual><origin xyz="0 0 0.03"/><geometry><box size="0.012 0.022 0.06"/></geometry></visual>
  </link>
  <!-- q = 0 is wide open (inner faces 85 mm apart); positive q closes. -->
  <joint name="left_jaw_joint" type="prismatic">
    <parent link="base"/><child link="left_jaw"/><origin xyz="0.0485 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.0425" effort="40" velocity="0.1"/>
  </joint>
  <joint name="right_jaw_joint" type="prismatic">
    <parent link="base"/><child link="right_jaw"/><origin xyz="-0.0485 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.0425" effort="40" velocity="0.1"/>
    <mimic joint="left_jaw_joint" multiplier="1" offset="0"/>
  </joint>
</robot>
