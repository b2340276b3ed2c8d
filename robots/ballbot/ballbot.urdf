<?xml version="1.0"?>
<!--
  3D ballbot: a rigid body balancing on a rigid ball, rolling without slip, no yaw.
  CMU ballbot parameters (U. Nagarajan, RSS 2010; Lauwers, Kantor, Hollis 2006;
  Nagarajan, Kantor, Hollis 2009); see robots/README.md for every value and its source.

  Tree (upright equilibrium = zero configuration):
    world -ball_x(P,x)-> ball_x_link -ball_y(P,y)-> ball_center
      ball_center -ball_ry(R,y; mimic ball_x, 1/r)-> ball_ry_link -ball_rx(R,x; mimic ball_y, -1/r)-> ball
      ball_center -lean_y(R,y)-> lean_y_link -lean_x(R,x)-> body
  Rolling: a rotation w about +y moves the centre by w x (0,0,r) = (w r, 0, 0), so
  ball_ry = x / r; a rotation about +x moves it by (0, -w r, 0), so ball_rx = -y / r.
  Motor torques (ball against body) are declared in ballbot.shapeplan.toml.
-->
<robot name="ballbot">
  <material name="ball_grey"><color rgba="0.25 0.25 0.28 1.0"/></material>
  <material name="body_white"><color rgba="0.88 0.88 0.90 1.0"/></material>
  <material name="head_red"><color rgba="0.75 0.12 0.10 1.0"/></material>

  <link name="world"/>

  <!-- ball centre translation: the ball centre sits at height r above the floor -->
  <joint name="ball_x" type="prismatic">
    <parent link="world"/>
    <child link="ball_x_link"/>
    <origin xyz="0 0 0.1058" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-100.0" upper="100.0" effort="0.0" velocity="5.0"/>
  </joint>
  <link name="ball_x_link"/>

  <joint name="ball_y" type="prismatic">
    <parent link="ball_x_link"/>
    <child link="ball_center"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-100.0" upper="100.0" effort="0.0" velocity="5.0"/>
  </joint>
  <link name="ball_center"/>

  <!-- ball orientation: two revolute joints driven by rolling (multiplier = +-1/r, r = 0.1058 m).
       Very wide limits so that a mimic-aware loader accepts them (mimic needs equal nq). -->
  <joint name="ball_ry" type="revolute">
    <parent link="ball_center"/>
    <child link="ball_ry_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1000000.0" upper="1000000.0" effort="20.0" velocity="50.0"/>
    <mimic joint="ball_x" multiplier="9.45179584120983" offset="0.0"/>
  </joint>
  <link name="ball_ry_link"/>

  <joint name="ball_rx" type="revolute">
    <parent link="ball_ry_link"/>
    <child link="ball"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1000000.0" upper="1000000.0" effort="20.0" velocity="50.0"/>
    <mimic joint="ball_y" multiplier="-9.45179584120983" offset="0.0"/>
  </joint>
  <link name="ball">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.44"/>
      <inertia ixx="0.0174" ixy="0.0" ixz="0.0" iyy="0.0174" iyz="0.0" izz="0.0174"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1058"/></geometry>
      <material name="ball_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1058"/></geometry>
    </collision>
  </link>

  <!-- body lean: pitch about y (top toward +x for a positive angle), then roll about x -->
  <joint name="lean_y" type="revolute">
    <parent link="ball_center"/>
    <child link="lean_y_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="20.0" velocity="10.0"/>
  </joint>
  <link name="lean_y_link"/>

  <joint name="lean_x" type="revolute">
    <parent link="lean_y_link"/>
    <child link="body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="20.0" velocity="10.0"/>
  </joint>
  <link name="body">
    <!-- COM l = 0.69 m above the ball centre; inertia about the body COM -->
    <inertial>
      <origin xyz="0 0 0.69" rpy="0 0 0"/>
      <mass value="51.66"/>
      <inertia ixx="12.59" ixy="0.0" ixz="0.0" iyy="12.59" iyz="0.0" izz="0.66"/>
    </inertial>
    <!-- illustrative shape only (the dynamics use the inertial above) -->
    <visual>
      <origin xyz="0 0 0.70" rpy="0 0 0"/>
      <geometry><cylinder radius="0.18" length="1.10"/></geometry>
      <material name="body_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 1.30" rpy="0 0 0"/>
      <geometry><sphere radius="0.12"/></geometry>
      <material name="head_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.70" rpy="0 0 0"/>
      <geometry><cylinder radius="0.18" length="1.10"/></geometry>
    </collision>
  </link>
</robot>
