<?xml version="1.0"?>
<!--
  Test arm: a 6-joint arm with Shuttle RMS-like proportions on an Orbiter-like base (tests only).
  Every value is ASSUMED for the tests (round public figures): total length about 15 m, booms of
  6.37 m and 7.06 m, boom radius 0.19 m (solid-rod inertias), arm mass about 430 kg; base 100 t with
  inertia (1.2e6, 8.7e6, 9.0e6) kg.m^2 and a product Ixz = 2.0e5 kg.m^2. Joints: shoulder yaw, shoulder
  pitch, elbow pitch, wrist pitch, wrist yaw, wrist roll; a fixed end-effector flange (20 kg) and a
  massless fixed tool0 leaf. Units SI, angles rad.
-->
<robot name="srms6_test">
  <link name="orbiter">
    <!-- ASSUMED Orbiter-like base, 100 t -->
    <inertial>
      <origin xyz="0.5 0.0 -0.2" rpy="0.0 0.0 0.0"/>
      <mass value="100000.0"/>
      <inertia ixx="1200000.0" ixy="0.0" ixz="200000.0" iyy="8700000.0" iyz="0.0" izz="9000000.0"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://orbiter/meshes/orbiter.dae"/></geometry>
    </visual>
  </link>
  <link name="shoulder_yaw_link">
    <inertial>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <mass value="40.0"/>
      <inertia ixx="1.1943333333333335" ixy="0.0" ixz="0.0" iyy="1.1943333333333335" iyz="0.0" izz="0.722"/>
    </inertial>
  </link>
  <link name="upper_arm">
    <inertial>
      <origin xyz="3.185 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="150.0"/>
      <inertia ixx="2.7075" ixy="0.0" ixz="0.0" iyy="508.56500000000005" iyz="0.0" izz="508.56500000000005"/>
    </inertial>
  </link>
  <link name="lower_arm">
    <!-- COM frame turned 0.02 rad about z -->
    <inertial>
      <origin xyz="3.53 0.0 0.0" rpy="0.0 0.0 0.02"/>
      <mass value="120.0"/>
      <inertia ixx="2.166" ixy="0.0" ixz="0.0" iyy="499.51899999999995" iyz="0.0" izz="499.51899999999995"/>
    </inertial>
  </link>
  <link name="wrist_pitch_link">
    <inertial>
      <origin xyz="0.25 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="30.0"/>
      <inertia ixx="0.5415" ixy="0.0" ixz="0.0" iyy="0.89575" iyz="0.0" izz="0.89575"/>
    </inertial>
  </link>
  <link name="wrist_yaw_link">
    <!-- a full inertia tensor -->
    <inertial>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <mass value="30.0"/>
      <inertia ixx="0.9" ixy="0.01" ixz="-0.02" iyy="0.95" iyz="0.015" izz="0.5"/>
    </inertial>
  </link>
  <link name="wrist_roll_link">
    <inertial>
      <origin xyz="0.6 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="40.0"/>
      <inertia ixx="0.722" ixy="0.0" ixz="0.0" iyy="5.1610000000000005" iyz="0.0" izz="5.1610000000000005"/>
    </inertial>
  </link>
  <link name="ee_flange">
    <!-- fixed to the wrist roll link: fused into it -->
    <inertial>
      <origin xyz="0.1 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="20.0"/>
      <inertia ixx="0.3" ixy="0.0" ixz="0.0" iyy="0.2" iyz="0.0" izz="0.2"/>
    </inertial>
  </link>
  <link name="tool0">
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="orbiter"/>
    <child link="shoulder_yaw_link"/>
    <origin xyz="10.5 -2.4 1.8" rpy="0.0 0.0 0.20943951023931956"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1300.0" velocity="0.03490658503988659"/>
  </joint>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder_yaw_link"/>
    <child link="upper_arm"/>
    <origin xyz="0.0 0.0 0.5" rpy="-1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-0.03490658503988659" upper="2.530727415391778" effort="1300.0" velocity="0.03490658503988659"/>
  </joint>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm"/>
    <child link="lower_arm"/>
    <origin xyz="6.37 0.0 0.0" rpy="0.0 0.0 -0.3490658503988659"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.792526803190927" upper="0.041887902047863905" effort="1100.0" velocity="0.04363323129985824"/>
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <parent link="lower_arm"/>
    <child link="wrist_pitch_link"/>
    <origin xyz="7.06 0.0 0.0" rpy="0.0 0.0 0.2617993877991494"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.111848394913139" upper="2.111848394913139" effort="650.0" velocity="0.06981317007977318"/>
  </joint>
  <joint name="wrist_yaw" type="revolute">
    <parent link="wrist_pitch_link"/>
    <child link="wrist_yaw_link"/>
    <origin xyz="0.5 0.0 0.0" rpy="1.5707963267948966 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.111848394913139" upper="2.111848394913139" effort="650.0" velocity="0.06981317007977318"/>
  </joint>
  <joint name="wrist_roll" type="continuous">
    <parent link="wrist_yaw_link"/>
    <child link="wrist_roll_link"/>
    <origin xyz="0.0 0.0 0.5" rpy="0.0 -1.5707963267948966 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit effort="650" velocity="0.0785"/>
  </joint>
  <joint name="flange_mount" type="fixed">
    <parent link="wrist_roll_link"/>
    <child link="ee_flange"/>
    <origin xyz="1.2 0.0 0.0" rpy="0.1 0.2 0.3"/>
  </joint>
  <joint name="tool0_mount" type="fixed">
    <parent link="ee_flange"/>
    <child link="tool0"/>
    <origin xyz="0.25 0.01 -0.02" rpy="0.0 1.5707963267948966 0.0"/>
  </joint>
</robot>
