<?xml version="1.0"?>
<!--
  Planar cart-pole with the classic benchmark parameters of Barto, Sutton & Anderson,
  IEEE Trans. SMC-13(5), 1983: cart 1.0 kg, pole 0.1 kg, pole half-length 0.5 m
  (uniform rod of length 1.0 m). See robots/README.md for every value and its source.

  The pole angle is measured from upright; a positive angle (rotation about +y) tilts the
  top of the pole toward +x. The cart is pushed by a force on cart_x (the <transmission>);
  the pole is passive. No sidecar is needed.
-->
<robot name="cartpole">
  <material name="cart_blue"><color rgba="0.15 0.35 0.70 1.0"/></material>
  <material name="pole_orange"><color rgba="0.95 0.55 0.10 1.0"/></material>

  <link name="world"/>

  <!-- the cart's frame is at the centre of its box, 0.05 m above the track -->
  <joint name="cart_x" type="prismatic">
    <parent link="world"/>
    <child link="cart"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100.0" upper="100.0" effort="10.0" velocity="10.0"/>
  </joint>
  <link name="cart">
    <!-- uniform box 0.4 x 0.2 x 0.1 m -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.004166666666666667" ixy="0.0" ixz="0.0" iyy="0.014166666666666668" iyz="0.0" izz="0.016666666666666666"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.2 0.1"/></geometry>
      <material name="cart_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.4 0.2 0.1"/></geometry>
    </collision>
  </link>

  <!-- hinge on the top face of the cart -->
  <joint name="pole" type="revolute">
    <parent link="cart"/>
    <child link="pole"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="20.0"/>
  </joint>
  <link name="pole">
    <!-- uniform rod, length 1.0 m, radius 0.01 m: m L^2 / 12 across, m a^2 / 2 along -->
    <inertial>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.008333333333333333" ixy="0.0" ixz="0.0" iyy="0.008333333333333333" iyz="0.0" izz="5e-06"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="1.0"/></geometry>
      <material name="pole_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="1.0"/></geometry>
    </collision>
  </link>

  <transmission name="cart_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="cart_x">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="cart_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
