<?xml version="1.0"?>
<!-- ARMAR-IIIb-like (FRH-4) five-finger fluidic hand, authored for GraspLab from primitive shapes.
     Palm frame: origin on the palm surface centre, +z out of the palm (the approach), +y toward the
     fingers, +x toward the index (radial) side. Palm 9 x 8 cm, split at y = -0.015 m: the palm DOF
     folds the heel (with the thumb) toward the fingers. Open hand (q = 0): fingers and thumb point
     along +z, leaning 17 deg outward (a C-shaped open hand); they close by positive
     rotation. Phalanges are capsules (index 45 + 40 mm, middle 48 + 42, ring 45 + 39, pinky 36 + 32,
     thumb 40 + 34); inertias are those of the enclosing solid cylinders and boxes.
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
      <inertia ixx="4.064500e-06" ixy="0" ixz="0" iyy="4.064500e-06" iyz="0" izz="7.040000e-07"/></inertial>
    <collision><origin xyz="0 0 0.0225"/><geometry><capsule radius="0.008" length="0.029"/></geometry></collision>
    <visual><origin xyz="0 0 0.0225"/><geometry><capsule radius="0.008" length="0.029"/></geometry></visual>
  </link>
  <link name="index_distal">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.016"/>
      <inertia ixx="2.389333e-06" ixy="0" ixz="0" iyy="2.389333e-06" iyz="0" izz="5.120000e-07"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><capsule radius="0.008" length="0.024"/></geometry></collision>
    <visual><origin xyz="0 0 0.02"/><geometry><capsule radius="0.008" length="0.024"/></geometry></visual>
  </link>
  <link name="middle_proximal">
    <inertial><origin xyz="0 0 0.024"/><mass value="0.024"/>
      <inertia ixx="4.992000e-06" ixy="0" ixz="0" iyy="4.992000e-06" iyz="0" izz="7.680000e-07"/></inertial>
    <collision><origin xyz="0 0 0.024"/><geometry><capsule radius="0.008" length="0.032"/></geometry></collision>
    <visual><origin xyz="0 0 0.024"/><geometry><capsule radius="0.008" length="0.032"/></geometry></visual>
  </link>
  <link name="middle_distal">
    <inertial><origin xyz="0 0 0.021"/><mass value="0.017"/>
      <inertia ixx="2.771000e-06" ixy="0" ixz="0" iyy="2.771000e-06" iyz="0" izz="5.440000e-07"/></inertial>
    <collision><origin xyz="0 0 0.021"/><geometry><capsule radius="0.008" length="0.026"/></geometry></collision>
    <visual><origin xyz="0 0 0.021"/><geometry><capsule radius="0.008" length="0.026"/></geometry></visual>
  </link>
  <link name="ring_proximal">
    <inertial><origin xyz="0 0 0.0225"/><mass value="0.022"/>
      <inertia ixx="4.064500e-06" ixy="0" ixz="0" iyy="4.064500e-06" iyz="0" izz="7.040000e-07"/></inertial>
    <collision><origin xyz="0 0 0.0225"/><geometry><capsule radius="0.008" length="0.029"/></geometry></collision>
    <visual><origin xyz="0 0 0.0225"/><geometry><capsule radius="0.008" length="0.029"/></geometry></visual>
  </link>
  <link name="ring_distal">
    <inertial><origin xyz="0 0 0.0195"/><mass value="0.016"/>
      <inertia ixx="2.284000e-06" ixy="0" ixz="0" iyy="2.284000e-06" iyz="0" izz="5.120000e-07"/></inertial>
    <collision><origin xyz="0 0 0.0195"/><geometry><capsule radius="0.008" length="0.023"/></geometry></collision>
    <visual><origin xyz="0 0 0.0195"/><geometry><capsule radius="0.008" length="0.023"/></geometry></visual>
  </link>
  <link name="pinky_proximal">
    <inertial><origin xyz="0 0 0.018"/><mass value="0.016"/>
      <inertia ixx="1.924000e-06" ixy="0" ixz="0" iyy="1.924000e-06" iyz="0" izz="3.920000e-07"/></inertial>
    <collision><origin xyz="0 0 0.018"/><geometry><capsule radius="0.007" length="0.022"/></geometry></collision>
    <visual><origin xyz="0 0 0.018"/><geometry><capsule radius="0.007" length="0.022"/></geometry></visual>
  </link>
  <link name="pinky_distal">
    <inertial><origin xyz="0 0 0.016"/><mass value="0.012"/>
      <inertia ixx="1.171000e-06" ixy="0" ixz="0" iyy="1.171000e-06" iyz="0" izz="2.940000e-07"/></inertial>
    <collision><origin xyz="0 0 0.016"/><geometry><capsule radius="0.007" length="0.018"/></geometry></collision>
    <visual><origin xyz="0 0 0.016"/><geometry><capsule radius="0.007" length="0.018"/></geometry></visual>
  </link>
  <link name="thumb_proximal">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.03"/>
      <inertia ixx="4.607500e-06" ixy="0" ixz="0" iyy="4.607500e-06" iyz="0" izz="1.215000e-06"/></inertial>
    <collision><origin xyz="0 0 0.02"/><geometry><capsule radius="0.009" length="0.022"/></geometry></collision>
    <visual><origin xyz="0 0 0.02"/><geometry><capsule radius="0.009" length="0.022"/></geometry></visual>
  </link>
  <link name="thumb_distal">
    <inertial><origin xyz="0 0 0.017"/><mass value="0.022"/>
      <inertia ixx="2.564833e-06" ixy="0" ixz="0" iyy="2.564833e-06" iyz="0" izz="8.910000e-07"/></inertial>
    <collision><origin xyz="0 0 0.017"/><geometry><capsule radius="0.009" length="0.016"/></geometry></collision>
    <visual><origin xyz="0 0 0.017"/><geometry><capsule radius="0.009" length="0.016"/></geometry></visual>
  </link>
  <joint name="palm_joint" type="revolute">
    <parent link="palm"/><child link="thenar"/><origin xyz="0 -0.015 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.7" effort="1.5" velocity="2"/>
  </joint>
  <joint name="index_proximal_joint" type="revolute">
    <parent link="palm"/><child link="index_proximal"/><origin xyz="0.029 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
  </joint>
  <joint name="index_distal_joint" type="revolute">
    <parent link="index_proximal"/><child link="index_distal"/><origin xyz="0 0 0.045"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.75" effort="0.5" velocity="2"/>
  </joint>
  <joint name="middle_proximal_joint" type="revolute">
    <parent link="palm"/><child link="middle_proximal"/><origin xyz="0.009 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
  </joint>
  <joint name="middle_distal_joint" type="revolute">
    <parent link="middle_proximal"/><child link="middle_distal"/><origin xyz="0 0 0.048"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.75" effort="0.5" velocity="2"/>
  </joint>
  <joint name="ring_proximal_joint" type="revolute">
    <parent link="palm"/><child link="ring_proximal"/><origin xyz="-0.011 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
  </joint>
  <joint name="ring_distal_joint" type="revolute">
    <parent link="ring_proximal"/><child link="ring_distal"/><origin xyz="0 0 0.045"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.75" effort="0.5" velocity="2"/>
    <mimic joint="ring_proximal_joint" multiplier="0.9" offset="0"/>
  </joint>
  <joint name="pinky_proximal_joint" type="revolute">
    <parent link="palm"/><child link="pinky_proximal"/><origin xyz="-0.03 0.04 0.008" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.9" effort="1" velocity="2"/>
    <mimic joint="ring_proximal_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="pinky_distal_joint" type="revolute">
    <parent link="pinky_proximal"/><child link="pinky_distal"/><origin xyz="0 0 0.036"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1.75" effort="0.5" velocity="2"/>
    <mimic joint="ring_proximal_joint" multiplier="0.9" offset="0"/>
  </joint>
  <joint name="thumb_proximal_joint" type="revolute">
    <parent link="thenar"/><child link="thumb_proximal"/><origin xyz="0.019 -0.025 0.008" rpy="0.3 0 0"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="1.9" effort="1.5" velocity="2"/>
  </joint>
  <joint name="thumb_distal_joint" type="revolute">
    <parent link="thumb_proximal"/><child link="thumb_distal"/><origin xyz="0 0 0.04"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="1.75" effort="0.7" velocity="2"/>
  </joint>
</robot>
