<?xml version="1.0"?>
<!-- ERNIE: planar five-link biped (torso, two thighs, two shanks), Table I of
     "Energetic Effects of Reaction Wheel Actuation on Underactuated Biped Robot Walking".
     Conventions (robots/README.md): x forward, z up, every joint rotates about +y, so a
     positive angle tips the link's distal end backward (towards -x); knee flexion is positive.
     q = 0: torso upright, both legs straight down, feet 0.72 m below the hip.
     Off-plane inertias (ixx, izz) do not enter planar motion; they equal iyy so that every
     inertia is a physical one. -->
<robot name="ernie">
  <material name="torso_yellow"><color rgba="0.95 0.8 0.1 1"/></material>
  <material name="thigh_red"><color rgba="0.8 0.15 0.1 1"/></material>
  <material name="shank_yellow"><color rgba="0.95 0.85 0.3 1"/></material>
  <material name="foot_black"><color rgba="0.1 0.1 0.1 1"/></material>

  <!-- torso: 13.6 kg, 0.28 m long, COM 0.14 m above the hip, 0.09 kg m^2 about its COM -->
  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <mass value="13.6"/>
      <inertia ixx="0.09" ixy="0" ixz="0" iyy="0.09" iyz="0" izz="0.09"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><box size="0.08 0.20 0.28"/></geometry>
      <material name="torso_yellow"/>
    </visual>
  </link>

  <!-- thighs: 1.5 kg, 0.36 m, COM 0.13 m below the hip, 0.02 kg m^2 -->
  <link name="left_thigh">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 0.06 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.05 0.03 0.36"/></geometry>
      <material name="thigh_red"/>
    </visual>
  </link>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0 0 -0.13" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.06 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.05 0.03 0.36"/></geometry>
      <material name="thigh_red"/>
    </visual>
  </link>

  <!-- shanks: 1.0 kg, 0.36 m, COM 0.12 m below the knee, 0.02 kg m^2 -->
  <link name="left_shank">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 0.06 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.04 0.025 0.36"/></geometry>
      <material name="shank_yellow"/>
    </visual>
  </link>
  <link name="right_shank">
    <inertial>
      <origin xyz="0 0 -0.12" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.06 -0.18" rpy="0 0 0"/>
      <geometry><box size="0.04 0.025 0.36"/></geometry>
      <material name="shank_yellow"/>
    </visual>
  </link>

  <!-- point feet: massless links on fixed joints at the shank ends -->
  <link name="left_foot">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>
  <link name="right_foot">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>

  <!-- hips at the bottom of the torso; 40 N m, 120 rpm = 12.566 rad/s (Table I);
       absolute-angle bounds are constraints of the optimiser, not joint limits -->
  <joint name="left_hip" type="revolute">
    <parent link="torso"/>
    <child link="left_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265359" upper="3.14159265359" effort="40" velocity="12.5663706144"/>
  </joint>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <!-- hardstop at zero flexion -->
    <limit lower="0" upper="3.14159265359" effort="40" velocity="12.5663706144"/>
  </joint>
  <joint name="left_foot_joint" type="fixed">
    <parent link="left_shank"/>
    <child link="left_foot"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
  </joint>
  <joint name="right_hip" type="revolute">
    <parent link="torso"/>
    <child link="right_thigh"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14159265359" upper="3.14159265359" effort="40" velocity="12.5663706144"/>
  </joint>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="3.14159265359" effort="40" velocity="12.5663706144"/>
  </joint>
  <joint name="right_foot_joint" type="fixed">
    <parent link="right_shank"/>
    <child link="right_foot"/>
    <origin xyz="0 0 -0.36" rpy="0 0 0"/>
  </joint>

  <!-- one Maxon motor with a 91:1 gearhead per joint -->
  <transmission name="left_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_hip_motor"><mechanicalReduction>91</mechanicalReduction></actuator>
  </transmission>
  <transmission name="left_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_knee"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="left_knee_motor"><mechanicalReduction>91</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_hip_motor"><mechanicalReduction>91</mechanicalReduction></actuator>
  </transmission>
  <transmission name="right_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_knee"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="right_knee_motor"><mechanicalReduction>91</mechanicalReduction></actuator>
  </transmission>
</robot>
