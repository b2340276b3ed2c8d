<?xml version="1.0"?>
<!--
  Cart-pole in 3D: a cart moving in x and y (both pushed, by transmissions) carrying a pole
  on two passive revolute joints. Classic parameters of Barto, Sutton & Anderson, IEEE
  Trans. SMC-13(5), 1983 (cart 1.0 kg, pole 0.1 kg, length 1.0 m); see robots/README.md.

  The x stage (cart_x_link) is idealised as massless, so both directions see the same
  translating mass m_c + m_p: M_xx = (m_c + m_p) I.
  Angles from upright: pole_y > 0 tilts the top toward +x; pole_x > 0 (rotation about +x)
  tilts it toward -y. No sidecar is needed.
-->
<robot name="cartpole3d">
  <material name="cart_blue"><color rgba="0.15 0.35 0.70 1.0"/></material>
  <material name="pole_orange"><color rgba="0.95 0.55 0.10 1.0"/></material>

  <link name="world"/>

  <joint name="cart_x" type="prismatic">
    <parent link="world"/>
    <child link="cart_x_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100.0" upper="100.0" effort="10.0" velocity="10.0"/>
  </joint>
  <!-- massless x stage -->
  <link name="cart_x_link"/>

  <joint name="cart_y" type="prismatic">
    <parent link="cart_x_link"/>
    <child link="cart"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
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

  <!-- two-axis hinge on the top face of the cart -->
  <joint name="pole_y" type="revolute">
    <parent link="cart"/>
    <child link="pole_y_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="0.0" velocity="20.0"/>
  </joint>
  <link name="pole_y_link"/>

  <joint name="pole_x" type="revolute">
    <parent link="pole_y_link"/>
    <child link="pole"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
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

  <transmission name="cart_x_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="cart_x">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="cart_x_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="cart_y_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="cart_y">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="cart_y_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
