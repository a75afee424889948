<?xml version="1.0"?>
<!-- ARMAR-IIIb-like (FRH-4) five-finger fluidic hand, authored for GraspLab from primitive shapes.
     Palm frame: origin on the palm surface centre, +z out of the palm (the approach), +y toward the
     fingers, +x toward the index (radial) side. Palm 9 x 8 cm, split at y = -0.015 m: the palm DOF
     folds the heel (with the thumb) toward the fingers. Open hand (q = 0): fingers and thumb point
     along +z, leaning 17 deg outward; they close by positive rotation.
     8 independent joints (encoders): palm, thumb x2, index x2, middle x2, ring proximal; ring distal
     and both pinky joints follow ring proximal through <mimic>. Total mass 0.587 kg. -->
<robot name="armar_iiib_hand">
  <link name="palm">
    <!-- metacarpal palm: valves and the three palm tactile sensors; frame on the palm surface centre -->
    <inertial><origin xyz="0 0.015 -0.0125"/><mass value="0.3"/>
      <inertia ixx="1.056250e-04" ixy="0" ixz="0" iyy="1.756250e-04" iyz="0" izz="2.500000e-04"/></inertial>
    <collision><origin xyz="0 0.015 -0.0125"/><geometry><box size="0.08 0.06 0.025"/></geometry></collision>
    <visual><origin xyz="0 0.015 -0.0125"/><geometry><box size="0.08 0.06 0.025"/></geometry></visual>
  </link>
  <link name="thenar">
    <!-- proximal palm (heel) with the thumb base; folds by the palm DOF -->
    <inertial><origin xyz="0 -0.015 -0.0125"/><mass value="0.09"/>
      <inertia ixx="1.143750e-05" ixy="0" ixz="0" iyy="5.268750e-05" iyz="0" izz="5.475000e-05"/></inertial>
    <collision><origin xyz="0 -0.015 -0.0125"/><geometry><box size="0.08 0.03 0.025"/></geometry></collision>
    <visual><origin xyz="0 -0.015 -0.0125"/><geometry><box size="0.08 0.03 0.025"/></geometry></visual>
  </link>
  <link name="index_proximal">
    <inertial><origin xyz="0 0 0.0225"/><mass value="0.022"/>
      <inertia ixx="4.181833e-06" ixy="0" ixz="0" iyy="4.306500e-06" iyz="0" izz="1.063333e-06"/></inertial>
    <collision><origin xyz="0 0 0.0225"/><geometry><box size="0.018 0.016 0.045"/></geometry></collision>
    <visual><origin xyz="0 0 0.0225"/><geometry><box size="0.018 0.016 0.045"/></geometry></visual>
  </link>
  <link name="index_distal">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.016"/>
      <inertia ixx="2.409813e-06" ixy="0" ixz="0" iyy="2.565333e-06" iyz="0" izz="7.084800e-07"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.018 0.0144 0.04"/></geometry></collision>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.018 0.0144 0.04"/></geometry></visual>
  </link>
  <link name="middle_proximal">
    <inertial><origin xyz="0 0 0.024"/><mass value="0.024"/>
      <inertia ixx="5.120000e-06" ixy="0" ixz="0" iyy="5.256000e-06" iyz="0" izz="1.160000e-06"/></inertial>
    <collision><origin xyz="0 0 0.024"/><geometry><box size="0.018 0.016 0.048"/></geometry></collision>
    <visual><origin xyz="0 0 0.024"/><geometry><box size="0.018 0.016 0.048"/></geometry></visual>
  </link>
  <link name="middle_distal">
    <inertial><origin xyz="0 0 0.021"/><mass value="0.017"/>
      <inertia ixx="2.792760e-06" ixy="0" ixz="0" iyy="2.958000e-06" iyz="0" izz="7.527600e-07"/></inertial>
    <collision><origin xyz="0 0 0.021"/><geometry><box size="0.018 0.0144 0.042"/></geometry></collision>
    <visual><origin xyz="0 0 0.021"/><geometry><box size="0.018 0.0144 0.042"/></geometry></visual>
  </link>
  <link name="ring_proximal">
    <inertial><origin xyz="0 0 0.0225"/><mass value="0.022"/>
      <inertia ixx="4.181833e-06" ixy="0" ixz="0" iyy="4.242333e-06" iyz="0" izz="9.991667e-07"/></inertial>
    <collision><origin xyz="0 0 0.0225"/><geometry><box size="0.017 0.016 0.045"/></geometry></collision>
    <visual><origin xyz="0 0 0.0225"/><geometry><box size="0.017 0.016 0.045"/></geometry></visual>
  </link>
  <link name="ring_distal">
    <inertial><origin xyz="0 0 0.0195"/><mass value="0.016"/>
      <inertia ixx="2.304480e-06" ixy="0" ixz="0" iyy="2.413333e-06" iyz="0" izz="6.618133e-07"/></inertial>
    <collision><origin xyz="0 0 0.0195"/><geometry><box size="0.017 0.0144 0.039"/></geometry></collision>
    <visual><origin xyz="0 0 0.0195"/><geometry><box size="0.017 0.0144 0.039"/></geometry></visual>
  </link>
  <link name="pinky_proximal">
    <inertial><origin xyz="0 0 0.018"/><mass value="0.016"/>
      <inertia ixx="1.989333e-06" ixy="0" ixz="0" iyy="2.028000e-06" iyz="0" izz="5.613333e-07"/></inertial>
    <collision><origin xyz="0 0 0.018"/><geometry><box size="0.015 0.014 0.036"/></geometry></collision>
    <visual><origin xyz="0 0 0.018"/><geometry><box size="0.015 0.014 0.036"/></geometry></visual>
  </link>
  <link name="pinky_distal">
    <inertial><origin xyz="0 0 0.016"/><mass value="0.012"/>
      <inertia ixx="1.182760e-06" ixy="0" ixz="0" iyy="1.249000e-06" iyz="0" izz="3.837600e-07"/></inertial>
    <collision><origin xyz="0 0 0.016"/><geometry><box size="0.015 0.0126 0.032"/></geometry></collision>
    <visual><origin xyz="0 0 0.016"/><geometry><box size="0.015 0.0126 0.032"/></geometry></visual>
  </link>
  <link name="thumb_proximal">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.03"/>
      <inertia ixx="4.810000e-06" ixy="0" ixz="0" iyy="5.000000e-06" iyz="0" izz="1.810000e-06"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.02 0.018 0.04"/></geometry></collision>
    <visual><origin xyz="0 0 0.02"/><geometry><box size="0.02 0.018 0.04"/></geometry></visual>
  </link>
  <link name="thumb_distal">
    <inertial><origin xyz="0 0 0.017"/><mass value="0.022"/>
      <inertia ixx="2.600473e-06" ixy="0" ixz="0" iyy="2.852667e-06" iyz="0" izz="1.214473e-06"/></inertial>
    <collision><origin xyz="0 0 0.017"/><geometry><box size="0.02 0.0162 0.034"/></geometry></collision>
    <visual><origin xyz="0 0 0.017"/><geometry><box size="0.02 0.0162 0.034"/></geometry></visual>
  </link>
  <joint name="palm_joint" type="revolute">
    <parent link="palm"/><child link="thenar"/><origin xyz="0 -0.015 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.7" effort="0.8" velocity="2"/>
  </joint>
  <joint name="index_proximal_joint" type="revolute">
    <parent link="palm"/><child link="index_proximal"/><origin xyz="0.029 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
  </joint>
  <joint name="index_distal_joint" type="revolute">
    <parent link="index_proximal"/><child link="index_distal"/><origin xyz="0 0 0.045"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.7" effort="0.5" velocity="2"/>
  </joint>
  <joint name="middle_proximal_joint" type="revolute">
    <parent link="palm"/><child link="middle_proximal"/><origin xyz="0.009 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
  </joint>
  <joint name="middle_distal_joint" type="revolute">
    <parent link="middle_proximal"/><child link="middle_distal"/><origin xyz="0 0 0.048"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.7" effort="0.5" velocity="2"/>
  </joint>
  <joint name="ring_proximal_joint" type="revolute">
    <parent link="palm"/><child link="ring_proximal"/><origin xyz="-0.011 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
  </joint>
  <joint name="ring_distal_joint" type="revolute">
    <parent link="ring_proximal"/><child link="ring_distal"/><origin xyz="0 0 0.045"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.7" effort="0.5" velocity="2"/>
    <mimic joint="ring_proximal_joint" multiplier="0.9" offset="0"/>
  </joint>
  <joint name="pinky_proximal_joint" type="revolute">
    <parent link="palm"/><child link="pinky_proximal"/><origin xyz="-0.03 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
    <mimic joint="ring_proximal_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="pinky_distal_joint" type="revolute">
    <parent link="pinky_proximal"/><child link="pinky_distal"/><origin xyz="0 0 0.036"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.7" effort="0.5" velocity="2"/>
    <mimic joint="ring_proximal_joint" multiplier="0.9" offset="0"/>
  </joint>
  <joint name="thumb_proximal_joint" type="revolute">
    <parent link="thenar"/><child link="thumb_proximal"/><origin xyz="0.019 -0.025 0.008" rpy="0.3 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="1.9" effort="1.5" velocity="2"/>
  </joint>
  <joint name="thumb_distal_joint" type="revolute">
    <parent link="thumb_proximal"/><child link="thumb_distal"/><origin xyz="0 0 0.04"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="1.7" effort="0.7" velocity="2"/>
  </joint>
</robot>
