<?xml version="1.0"?>
<!--
  segway: a small two-wheeled self-balancing robot (differential drive, inverted pendulum)

  base_link is the body: a 0.12 x 0.30 x 0.50 m box (x forward, y left, z up), its frame at
  the box centre, 0.30 m above the wheel axle. Two wheels on continuous joints, one motor each.

    body       10.0 kg, COM 0.28 m above the axle and 0.01 m ahead of it (battery forward)
    wheels     2 x 1.0 kg solid discs, radius 0.10 m, width 0.04 m
    track      0.40 m (wheel centre to wheel centre)
    motors     18 N m peak per wheel (direct drive), 20 rad/s (2 m/s at the rim)

  Both wheel axes are +y, so a positive command rolls either wheel forward (the CAD export
  of the right wheel would give 0 -1 0; we flipped it to keep one sign convention).
  Inertias are about each link's COM: the body's is the box's plus a small xz product from
  the battery offset; the wheels' are written in the cylinder frame (rpy 1.5708 0 0, axle
  along that frame's z), so izz is the spin inertia m r^2 / 2.
-->
<robot name="segway">

  <material name="grey"><color rgba="0.6 0.6 0.6 1.0"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1.0"/></material>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.30 0.50"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.12 0.30 0.50"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.01 0 -0.02" rpy="0 0 0"/>
      <mass value="10.0"/>
      <!-- box m (b^2 + c^2) / 12 etc.; ixz from the battery sitting forward and low -->
      <inertia ixx="0.283333" ixy="0.0" ixz="0.004"
               iyy="0.220333" iyz="0.0"
               izz="0.087"/>
    </inertial>
  </link>

  <link name="left_wheel">
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.0"/>
      <!-- solid disc: izz = m r^2 / 2 (spin), ixx = iyy = m (3 r^2 + w^2) / 12 -->
      <inertia ixx="0.00263333" ixy="0.0" ixz="0.0"
               iyy="0.00263333" iyz="0.0"
               izz="0.005"/>
    </inertial>
  </link>

  <link name="right_wheel">
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.10" length="0.04"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00263333" ixy="0.0" ixz="0.0"
               iyy="0.00263333" iyz="0.0"
               izz="0.005"/>
    </inertial>
  </link>

  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.20 -0.30" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="18.0" velocity="20.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.20 -0.30" rpy="0 0 0"/>
    <!-- +y like the left wheel: positive effort drives forward on both sides -->
    <axis xyz="0 1 0"/>
    <limit effort="18.0" velocity="20.0"/>
    <dynamics damping="0.0" friction="0.0"/>
  </joint>

  <transmission name="left_wheel_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_wheel_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="left_wheel_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>

  <transmission name="right_wheel_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_wheel_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="right_wheel_motor">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>

  <gazebo reference="left_wheel">
    <mu1>1.0</mu1>
    <mu2>1.0</mu2>
  </gazebo>
  <gazebo reference="right_wheel">
    <mu1>1.0</mu1>
    <mu2>1.0</mu2>
  </gazebo>
  <gazebo>
    <plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so">
      <robotNamespace>/segway</robotNamespace>
    </plugin>
  </gazebo>

</robot>
