<?xml version="1.0"?>
<!--
  A ballbot written the way pybullet users publish one (parameters chosen for the
  shapeplan docs, not taken from any robot): the body `base_link` is the root, with mass,
  and there is no world link - the simulator gives it six free degrees of freedom and the
  floor holds it up. The ball hangs below it on a `spherical` joint (pybullet's extension to
  URDF), its contact is a collision sphere, and its drive is named on the command line
  (`actuated=["ball_joint"]` in Python, the actuated option on the command line). The body's visual is a
  mesh beside the file (meshes/ballbot_body.obj). No sidecar.

  body 14 kg, COM 0.40 m above the ball centre; ball 2 kg, radius 0.12 m, a thin shell
  (I = 2/3 m r^2 = 0.0192 kg m^2).
-->
<robot name="pybullet_ballbot">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.30" rpy="0 0 0"/>
      <mass value="14.0"/>
      <inertia ixx="1.2" ixy="0" ixz="0" iyy="1.2" iyz="0" izz="0.15"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="meshes/ballbot_body.obj" scale="1 1 1"/></geometry>
      <material name="white"><color rgba="0.9 0.9 0.92 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.4" rpy="0 0 0"/>
      <geometry><cylinder radius="0.14" length="0.8"/></geometry>
    </collision>
  </link>

  <link name="imu_link"/>
  <joint name="imu_joint" type="fixed">
    <parent link="base_link"/>
    <child link="imu_link"/>
    <origin xyz="0 0 0.7" rpy="0 0 0"/>
  </joint>

  <joint name="ball_joint" type="spherical">
    <parent link="base_link"/>
    <child link="ball"/>
    <origin xyz="0 0 -0.10" rpy="0 0 0"/>
  </joint>
  <link name="ball">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.0192" ixy="0" ixz="0" iyy="0.0192" iyz="0" izz="0.0192"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.12"/></geometry>
      <material name="grey"><color rgba="0.3 0.3 0.33 1"/></material>
    </visual>
    <collision>
      <geometry><sphere radius="0.12"/></geometry>
    </collision>
  </link>
</robot>
