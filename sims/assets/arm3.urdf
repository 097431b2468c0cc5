<?xml version="1.0"?>
<!-- A three-joint arm with the NAO right arm's RShoulderPitch, RShoulderRoll and
     RElbowRoll limits (radians), written for ethobt; primitive shapes only.
     Link lengths follow the NAO: upper arm 0.105 m, forearm with hand about 0.11 m. -->
<robot name="arm3">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="blue"><color rgba="0.2 0.3 0.8 1"/></material>
  <material name="red"><color rgba="0.8 0.2 0.2 1"/></material>

  <link name="torso">
    <visual><geometry><box size="0.08 0.12 0.2"/></geometry><material name="grey"/></visual>
    <collision><geometry><box size="0.08 0.12 0.2"/></geometry></collision>
    <inertial><mass value="5.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
  </link>

  <joint name="RShoulderPitch" type="revolute">
    <parent link="torso"/><child link="shoulder"/>
    <origin xyz="0 -0.098 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0857" upper="2.0857" effort="5.0" velocity="8.0"/>
  </joint>
  <link name="shoulder">
    <visual><geometry><sphere radius="0.02"/></geometry><material name="blue"/></visual>
    <inertial><mass value="0.07"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>

  <joint name="RShoulderRoll" type="revolute">
    <parent link="shoulder"/><child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3265" upper="0.3142" effort="5.0" velocity="8.0"/>
  </joint>
  <link name="upper_arm">
    <visual><origin xyz="0.0525 0 0"/><geometry><box size="0.105 0.03 0.03"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.0525 0 0"/><geometry><box size="0.105 0.03 0.03"/></geometry></collision>
    <inertial><origin xyz="0.0525 0 0"/><mass value="0.16"/><inertia ixx="2e-5" ixy="0" ixz="0" iyy="1.6e-4" iyz="0" izz="1.6e-4"/></inertial>
  </link>

  <joint name="RElbowRoll" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.105 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.0349" upper="1.5446" effort="5.0" velocity="8.0"/>
  </joint>
  <link name="forearm">
    <visual><origin xyz="0.055 0 0"/><geometry><box size="0.11 0.025 0.025"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.055 0 0"/><geometry><box size="0.11 0.025 0.025"/></geometry></collision>
    <inertial><origin xyz="0.055 0 0"/><mass value="0.11"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1.1e-4" iyz="0" izz="1.1e-4"/></inertial>
  </link>

  <joint name="hand_fixed" type="fixed">
    <parent link="forearm"/><child link="hand"/>
    <origin xyz="0.11 0 0" rpy="0 0 0"/>
  </joint>
  <link name="hand">
    <visual><geometry><sphere radius="0.015"/></geometry><material name="red"/></visual>
    <inertial><mass value="0.03"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
  </link>
</robot>
