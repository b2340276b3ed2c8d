<?xml version="1.0"?>
<!--
  A cart-pole written the way Drake's examples write one (parameters chosen for the
  shapeplan docs): Drake's default XML namespace, joints without <limit> (Drake reads them
  as unbounded and unactuated unless a transmission says otherwise), the cart force as a
  Drake <transmission>. The cart slides on a rail fixed to the world.

  cart 2 kg, a 0.5 x 0.25 x 0.15 m box; pole 0.3 kg, a uniform rod 0.8 m long (radius
  0.015 m) on a hinge 0.075 m above the cart's centre, measured from upright.
-->
<robot xmlns="http://drake.mit.edu"
       xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
       name="drake_cartpole">
  <link name="world"/>
  <link name="cart">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.014167" ixy="0" ixz="0" iyy="0.045417" iyz="0" izz="0.052083"/>
    </inertial>
    <visual>
      <geometry><box size="0.5 0.25 0.15"/></geometry>
      <material><color rgba="0.2 0.6 0.3 1"/></material>
    </visual>
  </link>
  <link name="pole">
    <inertial>
      <origin xyz="0 0 0.4" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.016017" ixy="0" ixz="0" iyy="0.016017" iyz="0" izz="0.00003375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.4"/>
      <geometry><cylinder length="0.8" radius="0.015"/></geometry>
      <material><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
  </link>
  <joint name="x" type="prismatic">
    <parent link="world"/>
    <child link="cart"/>
    <origin xyz="0 0 0.075"/>
    <axis xyz="1 0 0"/>
  </joint>
  <joint name="theta" type="revolute">
    <parent link="cart"/>
    <child link="pole"/>
    <origin xyz="0 0 0.075"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0"/>
  </joint>
  <transmission type="SimpleTransmission" name="cart_force">
    <actuator name="force"/>
    <joint name="x"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
</robot>
