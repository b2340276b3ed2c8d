<?xml version="1.0"?>
<!--
  A two-wheeled balancer with two arms, written the way a Gazebo / ROS package ships one
  (parameters chosen for the shapeplan docs): the body `base_link` is the root, with mass,
  and no world link; two wheels on continuous joints with effort limits, their inertias
  and collision cylinders in a frame turned by rpy="1.5708 0 0"; two arms of two joints
  each; a ros_control <transmission> on every motor; Gazebo <gazebo> blocks and a
  differential-drive plugin; visual meshes in the package's meshes/ folder, exported in
  millimetres, referred to as package://two_wheeler_description/meshes/...

  body 8 kg (0.16 x 0.28 x 0.5 m), its centre 0.25 m above the axle; wheels 1 kg, radius
  0.1 m, 0.04 m wide, 0.4 m apart; upper arms 0.6 kg, 0.25 m; forearms 0.4 kg, 0.22 m.
-->
<robot name="two_wheeler">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.218933" ixy="0" ixz="0" iyy="0.183733" iyz="0" izz="0.069333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><mesh filename="package://two_wheeler_description/meshes/chassis.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="chassis_grey"><color rgba="0.55 0.57 0.6 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.16 0.28 0.5"/></geometry>
    </collision>
  </link>

  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <origin xyz="0 0.2 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="12" velocity="40"/>
    <dynamics damping="0.01" friction="0.0"/>
  </joint>
  <link name="left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0026333" ixy="0" ixz="0" iyy="0.0026333" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><mesh filename="package://two_wheeler_description/meshes/wheel.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="tyre"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.1" length="0.04"/></geometry>
    </collision>
  </link>

  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.2 -0.25" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="12" velocity="40"/>
    <dynamics damping="0.01" friction="0.0"/>
  </joint>
  <link name="right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0026333" ixy="0" ixz="0" iyy="0.0026333" iyz="0" izz="0.005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><mesh filename="package://two_wheeler_description/meshes/wheel.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="tyre"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.1" length="0.04"/></geometry>
    </collision>
  </link>

  <!-- arms: shoulders at the top corners of the body, hanging down at zero -->
  <joint name="left_shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="left_upper_arm"/>
    <origin xyz="0 0.165 0.22" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" effort="8" velocity="3"/>
  </joint>
  <link name="left_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.125"/>
      <mass value="0.6"/>
      <inertia ixx="0.0034" ixy="0" ixz="0" iyy="0.0034" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://two_wheeler_description/meshes/upper_arm.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="arm_blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
  </link>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper_arm"/>
    <child link="left_forearm"/>
    <origin xyz="0 0 -0.25"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.1" effort="5" velocity="3"/>
  </joint>
  <link name="left_forearm">
    <inertial>
      <origin xyz="0 0 -0.11"/>
      <mass value="0.4"/>
      <inertia ixx="0.0017" ixy="0" ixz="0" iyy="0.0017" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://two_wheeler_description/meshes/forearm.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="arm_blue"/>
    </visual>
  </link>

  <joint name="right_shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 -0.165 0.22" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1" upper="3.1" effort="8" velocity="3"/>
  </joint>
  <link name="right_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.125"/>
      <mass value="0.6"/>
      <inertia ixx="0.0034" ixy="0" ixz="0" iyy="0.0034" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://two_wheeler_description/meshes/upper_arm.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="arm_blue"/>
    </visual>
  </link>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_forearm"/>
    <origin xyz="0 0 -0.25"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.1" effort="5" velocity="3"/>
  </joint>
  <link name="right_forearm">
    <inertial>
      <origin xyz="0 0 -0.11"/>
      <mass value="0.4"/>
      <inertia ixx="0.0017" ixy="0" ixz="0" iyy="0.0017" iyz="0" izz="0.0001"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://two_wheeler_description/meshes/forearm.stl" scale="0.001 0.001 0.001"/></geometry>
      <material name="arm_blue"/>
    </visual>
  </link>

  <transmission name="left_wheel_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_wheel_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_wheel_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_wheel_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_wheel_joint"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_wheel_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
  <transmission name="left_shoulder_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_shoulder"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_shoulder_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
  <transmission name="left_elbow_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_elbow"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_elbow_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_shoulder_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_shoulder"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_shoulder_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_elbow_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_elbow"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_elbow_motor"><mechanicalReduction>50</mechanicalReduction></actuator>
  </transmission>

  <gazebo reference="left_wheel"><mu1>1.0</mu1><mu2>1.0</mu2></gazebo>
  <gazebo reference="right_wheel"><mu1>1.0</mu1><mu2>1.0</mu2></gazebo>
  <gazebo>
    <plugin name="diff_drive" filename="libgazebo_ros_diff_drive.so">
      <left_joint>left_wheel_joint</left_joint>
      <right_joint>right_wheel_joint</right_joint>
      <wheel_separation>0.4</wheel_separation>
      <wheel_diameter>0.2</wheel_diameter>
    </plugin>
    <plugin name="ros_control" filename="libgazebo_ros_control.so">
      <robotNamespace>/two_wheeler</robotNamespace>
    </plugin>
  </gazebo>
</robot>
