<?xml version="1.0"?>
<!--
  Planar wheeled inverted pendulum (a two-wheeled balancing robot constrained to a plane;
  the two wheels are lumped into one link). Representative values of a research-scale
  robot, inertias computed from the stated geometry; see robots/README.md.

  Tree (upright equilibrium = zero configuration):
    world -base_x(P,x)-> axle -wheel(continuous,y)-> wheel
                          axle -lean(R,y)-> body
  Rolling without slip, wheel = base_x / r_w (r_w = 0.08 m), is declared in
  wheeled_pendulum.shapeplan.toml, together with the motor between wheel and body: a
  continuous joint (nq = 2) cannot <mimic> a prismatic one (nq = 1) in Pinocchio.
  A positive lean (rotation about +y) tilts the top of the body toward +x.
-->
<robot name="wheeled_pendulum">
  <material name="tyre_black"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="hub_grey"><color rgba="0.70 0.70 0.72 1.0"/></material>
  <material name="body_green"><color rgba="0.20 0.55 0.35 1.0"/></material>

  <link name="world"/>

  <!-- the wheel centre (axle) sits at height r_w = 0.08 m above the floor -->
  <joint name="base_x" type="prismatic">
    <parent link="world"/>
    <child link="axle"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100.0" upper="100.0" effort="0.0" velocity="4.0"/>
  </joint>
  <!-- a pure frame at the wheel centre; the visual is the (non-rotating) axle rod -->
  <link name="axle">
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.008" length="0.36"/></geometry>
      <material name="hub_grey"/>
    </visual>
  </link>

  <joint name="wheel" type="continuous">
    <parent link="axle"/>
    <child link="wheel"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="10.0" velocity="50.0"/>
  </joint>
  <link name="wheel">
    <!-- two solid discs (0.5 kg, radius 0.08 m, thickness 0.03 m) at y = +-0.18 m, lumped -->
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.034075" ixy="0.0" ixz="0.0" iyy="0.0032" iyz="0.0" izz="0.034075"/>
    </inertial>
    <visual>
      <origin xyz="0 0.18 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.08" length="0.03"/></geometry>
      <material name="tyre_black"/>
    </visual>
    <visual>
      <origin xyz="0 -0.18 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.08" length="0.03"/></geometry>
      <material name="tyre_black"/>
    </visual>
    <!-- spokes, so that the wheel's rotation is visible -->
    <visual>
      <origin xyz="0 0.197 0" rpy="0 0 0"/>
      <geometry><box size="0.14 0.004 0.02"/></geometry>
      <material name="hub_grey"/>
    </visual>
    <visual>
      <origin xyz="0 -0.197 0" rpy="0 0 0"/>
      <geometry><box size="0.14 0.004 0.02"/></geometry>
      <material name="hub_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0.18 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.08" length="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.18 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.08" length="0.03"/></geometry>
    </collision>
  </link>

  <joint name="lean" type="revolute">
    <parent link="axle"/>
    <child link="body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="10.0" velocity="20.0"/>
  </joint>
  <link name="body">
    <!-- uniform box 0.12 (x) x 0.30 (y) x 0.50 (z) m, 6.0 kg, from 0.05 m to 0.55 m above the axle -->
    <inertial>
      <origin xyz="0 0 0.30" rpy="0 0 0"/>
      <mass value="6.0"/>
      <inertia ixx="0.17" ixy="0.0" ixz="0.0" iyy="0.1322" iyz="0.0" izz="0.0522"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.30" rpy="0 0 0"/>
      <geometry><box size="0.12 0.30 0.50"/></geometry>
      <material name="body_green"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.30" rpy="0 0 0"/>
      <geometry><box size="0.12 0.30 0.50"/></geometry>
    </collision>
  </link>
</robot>
