<?xml version="1.0"?>
<!-- Barrett BH8-280, authored for GraspLab from public dimensions (see README).
     Palm frame: origin on the palm surface centre, +z out of the palm (the approach).
     Knuckle 50 mm, proximal 70 mm, distal 56 mm; distal follows proximal (q/3 + 42.46 deg). -->
<robot name="barrett_bh8_280">
  <link name="palm">
    <inertial><origin xyz="0 0 -0.04"/><mass value="0.8"/>
      <inertia ixx="9.266667e-04" ixy="0" ixz="0" iyy="9.266667e-04" iyz="0" izz="1.000000e-03"/></inertial>
    <collision><origin xyz="0 0 -0.04"/><geometry><box size="0.1 0.09 0.08"/></geometry></collision>
    <visual><origin xyz="0 0 -0.04"/><geometry><cylinder radius="0.05" length="0.08"/></geometry></visual>
  </link>
  <link name="f1_knuckle">
    <inertial><origin xyz="0 0.025 -0.01"/><mass value="0.06"/>
      <inertia ixx="1.450000e-05" ixy="0" ixz="0" iyy="5.125000e-06" iyz="0" izz="1.562500e-05"/></inertial>
    <collision><origin xyz="0 0.025 -0.01"/><geometry><box size="0.025 0.05 0.02"/></geometry></collision>
    <visual><origin xyz="0 0.025 -0.01"/><geometry><box size="0.025 0.05 0.02"/></geometry></visual>
  </link>
  <link name="f1_proximal">
    <inertial><origin xyz="0 0 0.035"/><mass value="0.07"/>
      <inertia ixx="3.091667e-05" ixy="0" ixz="0" iyy="3.222917e-05" iyz="0" izz="5.979167e-06"/></inertial>
    <collision><origin xyz="0 0 0.035"/><geometry><box size="0.025 0.02 0.07"/></geometry></collision>
    <visual><origin xyz="0 0 0.035"/><geometry><box size="0.025 0.02 0.07"/></geometry></visual>
  </link>
  <link name="f1_distal">
    <inertial><origin xyz="0 0 0.028"/><mass value="0.05"/>
      <inertia ixx="1.441667e-05" ixy="0" ixz="0" iyy="1.567083e-05" iyz="0" izz="3.954167e-06"/></inertial>
    <collision><origin xyz="0 0 0.028"/><geometry><box size="0.025 0.018 0.056"/></geometry></collision>
    <visual><origin xyz="0 0 0.028"/><geometry><box size="0.025 0.018 0.056"/></geometry></visual>
  </link>
  <link name="f2_knuckle">
    <inertial><origin xyz="0 0.025 -0.01"/><mass value="0.06"/>
      <inertia ixx="1.450000e-05" ixy="0" ixz="0" iyy="5.125000e-06" iyz="0" izz="1.562500e-05"/></inertial>
    <collision><origin xyz="0 0.025 -0.01"/><geometry><box size="0.025 0.05 0.02"/></geometry></collision>
    <visual><origin xyz="0 0.025 -0.01"/><geometry><box size="0.025 0.05 0.02"/></geometry></visual>
  </link>
  <link name="f2_proximal">
    <inertial><origin xyz="0 0 0.035"/><mass value="0.07"/>
      <inertia ixx="3.091667e-05" ixy="0" ixz="0" iyy="3.222917e-05" iyz="0" izz="5.979167e-06"/></inertial>
    <collision><origin xyz="0 0 0.035"/><geometry><box size="0.025 0.02 0.07"/></geometry></collision>
    <visual><origin xyz="0 0 0.035"/><geometry><box size="0.025 0.02 0.07"/></geometry></visual>
  </link>
  <link name="f2_distal">
    <inertial><origin xyz="0 0 0.028"/><mass value="0.05"/>
      <inertia ixx="1.441667e-05" ixy="0" ixz="0" iyy="1.567083e-05" iyz="0" izz="3.954167e-06"/></inertial>
    <collision><origin xyz="0 0 0.028"/><geometry><box size="0.025 0.018 0.056"/></geometry></collision>
    <visual><origin xyz="0 0 0.028"/><geometry><box size="0.025 0.018 0.056"/></geometry></visual>
  </link>
  <link name="f3_knuckle">
    <inertial><origin xyz="0 0.025 -0.01"/><mass value="0.06"/>
      <inertia ixx="1.450000e-05" ixy="0" ixz="0" iyy="5.125000e-06" iyz="0" izz="1.562500e-05"/></inertial>
    <collision><origin xyz="0 0.025 -0.01"/><geometry><box size="0.025 0.05 0.02"/></geometry></collision>
    <visual><origin xyz="0 0.025 -0.01"/><geometry><box size="0.025 0.05 0.02"/></geometry></visual>
  </link>
  <link name="f3_proximal">
    <inertial><origin xyz="0 0 0.035"/><mass value="0.07"/>
      <inertia ixx="3.091667e-05" ixy="0" ixz="0" iyy="3.222917e-05" iyz="0" izz="5.979167e-06"/></inertial>
    <collision><origin xyz="0 0 0.035"/><geometry><box size="0.025 0.02 0.07"/></geometry></collision>
    <visual><origin xyz="0 0 0.035"/><geometry><box size="0.025 0.02 0.07"/></geometry></visual>
  </link>
  <link name="f3_distal">
    <inertial><origin xyz="0 0 0.028"/><mass value="0.05"/>
      <inertia ixx="1.441667e-05" ixy="0" ixz="0" iyy="1.567083e-05" iyz="0" izz="3.954167e-06"/></inertial>
    <collision><origin xyz="0 0 0.028"/><geometry><box size="0.025 0.018 0.056"/></geometry></collision>
    <visual><origin xyz="0 0 0.028"/><geometry><box size="0.025 0.018 0.056"/></geometry></visual>
  </link>
  <joint name="f1_spread" type="revolute">
    <parent link="palm"/><child link="f1_knuckle"/><origin xyz="0.025 0.035 0"/><axis xyz="0 0 -1"/>
    <limit lower="0" upper="3.1416" effort="2" velocity="1"/>
  </joint>
  <joint name="f2_spread" type="revolute">
    <parent link="palm"/><child link="f2_knuckle"/><origin xyz="-0.025 0.035 0"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="3.1416" effort="2" velocity="1"/>
    <mimic joint="f1_spread" multiplier="1" offset="0"/>
  </joint>
  <joint name="f3_base" type="fixed">
    <parent link="palm"/><child link="f3_knuckle"/><origin xyz="0 -0.035 0" rpy="0 0 3.14159265"/>
  </joint>
  <joint name="f1_proximal_joint" type="revolute">
    <parent link="f1_knuckle"/><child link="f1_proximal"/><origin xyz="0 0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="2.44" effort="1.5" velocity="2"/>
  </joint>
  <joint name="f1_distal_joint" type="revolute">
    <parent link="f1_proximal"/><child link="f1_distal"/><origin xyz="0 0 0.07"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="2"/>
    <mimic joint="f1_proximal_joint" multiplier="0.3333" offset="0.7411"/>
  </joint>
  <joint name="f2_proximal_joint" type="revolute">
    <parent link="f2_knuckle"/><child link="f2_proximal"/><origin xyz="0 0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="2.44" effort="1.5" velocity="2"/>
  </joint>
  <joint name="f2_distal_joint" type="revolute">
    <parent link="f2_proximal"/><child link="f2_distal"/><origin xyz="0 0 0.07"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="2"/>
    <mimic joint="f2_proximal_joint" multiplier="0.3333" offset="0.7411"/>
  </joint>
  <joint name="f3_proximal_joint" type="revolute">
    <parent link="f3_knuckle"/><child link="f3_proximal"/><origin xyz="0 0.05 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="2.44" effort="1.5" velocity="2"/>
  </joint>
  <joint name="f3_distal_joint" type="revolute">
    <parent link="f3_proximal"/><child link="f3_distal"/><origin xyz="0 0 0.07"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="2"/>
    <mimic joint="f3_proximal_joint" multiplier="0.3333" offset="0.7411"/>
  </joint>
</robot>
