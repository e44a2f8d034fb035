<?xml version="1.0"?>
<!-- Test arm (a 3-joint arm on a 50 kg base; tests only): 3 hinges of 0.5 m links of 2.0 kg (solid rods of
     radius 0.04 m), axes cycling z, y, x, a massless fixed tool0 leaf. Units SI, angles rad. -->
<robot name="arm3_test">
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="50.0"/>
      <inertia ixx="5.0" ixy="0.0" ixz="0.0" iyy="6.0" iyz="0.0" izz="4.5"/>
    </inertial>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <mass value="2.0"/>
      <inertia ixx="0.04246666666666667" ixy="0.0" ixz="0.0" iyy="0.04246666666666667" iyz="0.0" izz="0.0016"/>
    </inertial>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.0 0.0 0.3" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.0" upper="3.0" effort="30.0" velocity="1.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <mass value="2.0"/>
      <inertia ixx="0.04246666666666667" ixy="0.0" ixz="0.0" iyy="0.04246666666666667" iyz="0.0" izz="0.0016"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.0 0.0 0.5" rpy="0.3 -0.2 0.1"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="20.0" velocity="1.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.0 0.0 0.25" rpy="0.0 0.0 0.0"/>
      <mass value="2.0"/>
      <inertia ixx="0.04246666666666667" ixy="0.0" ixz="0.0" iyy="0.04246666666666667" iyz="0.0" izz="0.0016"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.0 0.0 0.5" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.0" upper="3.0" effort="10.0" velocity="1.0"/>
  </joint>
  <link name="tool0">
  </link>
  <joint name="tool0_fixed" type="fixed">
    <parent link="link3"/>
    <child link="tool0"/>
    <origin xyz="0.0 0.05 0.5" rpy="0.0 0.0 1.5707963267948966"/>
  </joint>
</robot>
