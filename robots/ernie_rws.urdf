<?xml version='1.0' encoding='utf-8'?>
<robot name="ernie_rws_10kg">
  <link name="torso">
    <inertial>
      <origin xyz="0.0 0.0 0.14" rpy="0.0 -0.0 0.0"/>
      <mass value="13.6"/>
      <inertia ixx="0.09" ixy="0.0" ixz="0.0" iyy="0.09" iyz="0.0" izz="0.09"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.08 0.2 0.28"/>
      </geometry>
      <origin xyz="0.0 0.0 0.14" rpy="0.0 -0.0 0.0"/>
      <material name="torso_yellow"/>
    </visual>
  </link>
  <link name="left_thigh">
    <inertial>
      <origin xyz="0.0 0.0 -0.13" rpy="0.0 -0.0 0.0"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" ixy="0.0" ixz="0.0" iyy="0.02" iyz="0.0" izz="0.02"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.05 0.03 0.36"/>
      </geometry>
      <origin xyz="0.0 0.06 -0.18" rpy="0.0 -0.0 0.0"/>
      <material name="thigh_red"/>
    </visual>
  </link>
  <link name="right_thigh">
    <inertial>
      <origin xyz="0.0 0.0 -0.13" rpy="0.0 -0.0 0.0"/>
      <mass value="1.5"/>
      <inertia ixx="0.02" ixy="0.0" ixz="0.0" iyy="0.02" iyz="0.0" izz="0.02"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.05 0.03 0.36"/>
      </geometry>
      <origin xyz="0.0 -0.06 -0.18" rpy="0.0 -0.0 0.0"/>
      <material name="thigh_red"/>
    </visual>
  </link>
  <link name="left_shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.12" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.02" ixy="0.0" ixz="0.0" iyy="0.02" iyz="0.0" izz="0.02"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.04 0.025 0.36"/>
      </geometry>
      <origin xyz="0.0 0.06 -0.18" rpy="0.0 -0.0 0.0"/>
      <material name="shank_yellow"/>
    </visual>
  </link>
  <link name="right_shank">
    <inertial>
      <origin xyz="0.0 0.0 -0.12" rpy="0.0 -0.0 0.0"/>
      <mass value="1.0"/>
      <inertia ixx="0.02" ixy="0.0" ixz="0.0" iyy="0.02" iyz="0.0" izz="0.02"/>
    </inertial>
    <visual>
      <geometry>
        <box size="0.04 0.025 0.36"/>
      </geometry>
      <origin xyz="0.0 -0.06 -0.18" rpy="0.0 -0.0 0.0"/>
      <material name="shank_yellow"/>
    </visual>
  </link>
  <link name="left_foot">
    <visual>
      <geometry>
        <sphere radius="0.02"/>
      </geometry>
      <material name="foot_black"/>
    </visual>
  </link>
  <link name="right_foot">
    <visual>
      <geometry>
        <sphere radius="0.02"/>
      </geometry>
      <material name="foot_black"/>
    </visual>
  </link>
  <link name="wheel">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
      <mass value="10.0"/>
      <inertia ixx="0.05000000000000001" ixy="0.0" ixz="0.0" iyy="0.10000000000000002" iyz="0.0" izz="0.05000000000000001"/>
    </inertial>
    <visual name="wheel_disc">
      <geometry>
        <cylinder radius="0.1" length="0.02"/>
      </geometry>
      <origin xyz="0.0 0.13 0.0" rpy="1.5707963267948966 -0.0 0.0"/>
      <material name="wheel_black">
        <color rgba="0.1 0.1 0.1 1.0"/>
      </material>
    </visual>
    <visual name="wheel_marker">
      <geometry>
        <box size="0.02 0.025 0.08000000000000002"/>
      </geometry>
      <origin xyz="0.0 0.13 0.06" rpy="0.0 -0.0 0.0"/>
      <material name="wheel_white">
        <color rgba="0.95 0.95 0.95 1.0"/>
      </material>
    </visual>
  </link>
  <joint name="left_hip" type="revolute">
    <parent link="torso"/>
    <child link="left_thigh"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="40.0" velocity="12.5663706144" lower="-3.14159265359" upper="3.14159265359"/>
  </joint>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh"/>
    <child link="left_shank"/>
    <origin xyz="0.0 0.0 -0.36" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="40.0" velocity="12.5663706144" lower="0.0" upper="3.14159265359"/>
  </joint>
  <joint name="left_foot_joint" type="fixed">
    <parent link="left_shank"/>
    <child link="left_foot"/>
    <origin xyz="0.0 0.0 -0.36" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="right_hip" type="revolute">
    <parent link="torso"/>
    <child link="right_thigh"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="40.0" velocity="12.5663706144" lower="-3.14159265359" upper="3.14159265359"/>
  </joint>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/>
    <child link="right_shank"/>
    <origin xyz="0.0 0.0 -0.36" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="40.0" velocity="12.5663706144" lower="0.0" upper="3.14159265359"/>
  </joint>
  <joint name="right_foot_joint" type="fixed">
    <parent link="right_shank"/>
    <child link="right_foot"/>
    <origin xyz="0.0 0.0 -0.36" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="wheel_joint" type="continuous">
    <parent link="torso"/>
    <child link="wheel"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit effort="20.0" velocity="25.132741228718345"/>
  </joint>
  <material name="torso_yellow">
    <color rgba="0.95 0.8 0.1 1.0"/>
  </material>
  <material name="thigh_red">
    <color rgba="0.8 0.15 0.1 1.0"/>
  </material>
  <material name="shank_yellow">
    <color rgba="0.95 0.85 0.3 1.0"/>
  </material>
  <material name="foot_black">
    <color rgba="0.1 0.1 0.1 1.0"/>
  </material>
  <transmission name="left_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_hip">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="left_hip_motor">
      <mechanicalReduction>91</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="left_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_knee">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="left_knee_motor">
      <mechanicalReduction>91</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="right_hip_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_hip">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="right_hip_motor">
      <mechanicalReduction>91</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="right_knee_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_knee">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="right_knee_motor">
      <mechanicalReduction>91</mechanicalReduction>
    </actuator>
  </transmission>
  <transmission name="wheel_joint_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="wheel_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="wheel_motor">
      <mechanicalReduction>45.5</mechanicalReduction>
    </actuator>
  </transmission>
</robot>
