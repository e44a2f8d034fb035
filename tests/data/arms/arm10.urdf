<?xml version="1.0"?>
<!-- Test arm (a 10-joint arm on a 500 kg base; tests only): 10 hinges of 0.4 m links of 3.0 kg (solid rods of
     radius 0.04 m), axes cycling z, y, x, a massless fixed tool0 leaf. Units SI, angles rad. -->
<robot name="arm10_test">
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="500.0"/>
      <inertia ixx="50.0" ixy="0.0" ixz="0.0" iyy="60.0" iyz="0.0" izz="45.0"/>
    </inertial>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.3" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.0" upper="3.0" effort="100.0" velocity="1.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="90.0" velocity="1.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="80.0" velocity="1.0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.0" upper="3.0" effort="70.0" velocity="1.0"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="60.0" velocity="1.0"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.3 -0.2 0.1"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="50.0" velocity="1.0"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.0" upper="3.0" effort="40.0" velocity="1.0"/>
  </joint>
  <link name="link8">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint8" type="revolute">
    <parent link="link7"/>
    <child link="link8"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="30.0" velocity="1.0"/>
  </joint>
  <link name="link9">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint9" type="revolute">
    <parent link="link8"/>
    <child link="link9"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="20.0" velocity="1.0"/>
  </joint>
  <link name="link10">
    <inertial>
      <origin xyz="0.0 0.0 0.2" rpy="0.0 0.0 0.0"/>
      <mass value="3.0"/>
      <inertia ixx="0.04120000000000001" ixy="0.0" ixz="0.0" iyy="0.04120000000000001" iyz="0.0" izz="0.0024"/>
    </inertial>
  </link>
  <joint name="joint10" type="revolute">
    <parent link="link9"/>
    <child link="link10"/>
    <origin xyz="0.0 0.0 0.4" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.0" upper="3.0" effort="10.0" velocity="1.0"/>
  </joint>
  <link name="tool0">
  </link>
  <joint name="tool0_fixed" type="fixed">
    <parent link="link10"/>
    <child link="tool0"/>
    <origin xyz="0.0 0.05 0.4" rpy="0.0 0.0 1.5707963267948966"/>
  </joint>
</robot>
