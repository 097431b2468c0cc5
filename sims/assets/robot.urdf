<?xml version="1.0"?>
<!-- Two-wheeled differential-drive robot of Sec. 5.1 of the ASM paper, written for ethobt.
     Primitive shapes only. Base frame: origin on the wheel axle midpoint, x forward, z up;
     spawn it at z = 0.035 (the wheel radius). Wheel track 0.20 m, wheel radius 0.035 m.
     A rear ball caster carries the tail; a front skid 1 mm above the floor only stops pitching.
     The front bumper (face at x = 0.125) pushes the box; the camera sits on a pan/tilt head
     0.25 m above the floor, 0.04 m behind the axle. -->
<robot name="ethobt_diffbot">
  <material name="grey"><color rgba="0.55 0.55 0.55 1"/></material>
  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="light"><color rgba="0.8 0.8 0.8 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="-0.03 0 0.02"/>
      <mass value="1.5"/>
      <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.009"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.11" length="0.06"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025"/>
      <geometry><cylinder radius="0.11" length="0.06"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <inertial><mass value="0.1"/>
      <inertia ixx="3e-5" ixy="0" ixz="0" iyy="6e-5" iyz="0" izz="3e-5"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="dark"/></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="left_wheel"/>
    <origin xyz="0 0.1 0"/><axis xyz="0 1 0"/>
  </joint>

  <link name="right_wheel">
    <inertial><mass value="0.1"/>
      <inertia ixx="3e-5" ixy="0" ixz="0" iyy="6e-5" iyz="0" izz="3e-5"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry>
      <material name="dark"/></visual>
    <collision><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.035" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/><child link="right_wheel"/>
    <origin xyz="0 -0.1 0"/><axis xyz="0 1 0"/>
  </joint>

  <link name="rear_caster">
    <inertial><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <visual><geometry><sphere radius="0.015"/></geometry><material name="dark"/></visual>
    <collision><geometry><sphere radius="0.015"/></geometry></collision>
  </link>
  <joint name="rear_caster_joint" type="fixed">
    <parent link="base_link"/><child link="rear_caster"/><origin xyz="-0.085 0 -0.02"/>
  </joint>

  <link name="front_skid">
    <inertial><mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <visual><geometry><sphere radius="0.014"/></geometry><material name="dark"/></visual>
    <collision><geometry><sphere radius="0.014"/></geometry></collision>
  </link>
  <joint name="front_skid_joint" type="fixed">
    <parent link="base_link"/><child link="front_skid"/><origin xyz="0.085 0 -0.02"/>
  </joint>

  <link name="bumper">
    <inertial><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
    <visual><geometry><box size="0.02 0.2 0.05"/></geometry><material name="light"/></visual>
    <collision><geometry><box size="0.02 0.2 0.05"/></geometry></collision>
  </link>
  <joint name="bumper_joint" type="fixed">
    <parent link="base_link"/><child link="bumper"/><origin xyz="0.115 0 0.02"/>
  </joint>

  <link name="mast">
    <inertial><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-6"/></inertial>
    <visual><origin xyz="0 0 0.09"/><geometry><cylinder radius="0.008" length="0.15"/></geometry>
      <material name="dark"/></visual>
  </link>
  <joint name="mast_joint" type="fixed">
    <parent link="base_link"/><child link="mast"/><origin xyz="-0.04 0 0.03"/>
  </joint>

  <link name="pan_link">
    <inertial><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <visual><geometry><cylinder radius="0.015" length="0.01"/></geometry><material name="grey"/>
    </visual>
  </link>
  <joint name="pan_joint" type="revolute">
    <parent link="mast"/><child link="pan_link"/><origin xyz="0 0 0.17"/><axis xyz="0 0 1"/>
    <limit lower="-1.5708" upper="1.5708" effort="1" velocity="3"/>
  </joint>

  <link name="camera_link">
    <inertial><mass value="0.02"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <visual><geometry><box size="0.03 0.04 0.025"/></geometry><material name="dark"/></visual>
  </link>
  <joint name="tilt_joint" type="revolute">
    <parent link="pan_link"/><child link="camera_link"/><origin xyz="0 0 0.015"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.8" upper="0.8" effort="1" velocity="3"/>
  </joint>
</robot>
