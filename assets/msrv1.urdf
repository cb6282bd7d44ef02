<?xml version="1.0"?>
<robot name="msrv1">
  <material name="body"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>
  <material name="plate"><color rgba="1 1 1 1"/></material>
  <link name="chassis">
    <contact><lateral_friction value="0.01"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.27"/>
      <inertia ixx="0.0002525625" iyy="0.0003515625" izz="0.000549" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.0025"/><geometry><box size="0.12 0.1 0.035"/></geometry>
      <material name="body"/></visual>
    <collision><origin xyz="0 0 0.0025"/><geometry><box size="0.12 0.1 0.035"/></geometry>
    </collision>
    <collision><origin xyz="0.05 0 -0.015"/>
      <geometry><sphere radius="0.005"/></geometry></collision>
    <collision><origin xyz="-0.05 0 -0.015"/>
      <geometry><sphere radius="0.005"/></geometry></collision>
  </link>
  <link name="left_wheel">
    <contact><lateral_friction value="1"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="5.1e-05" iyy="0.000102" izz="5.1e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.02" length="0.01"/></geometry>
      <material name="tyre"/></visual>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="chassis"/><child link="left_wheel"/>
    <origin xyz="0 0.045 0"/><axis xyz="0 1 0"/>
  </joint>
  <link name="right_wheel">
    <contact><lateral_friction value="1"/></contact>
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="5.1e-05" iyy="0.000102" izz="5.1e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.57079633 0 0"/>
      <geometry><cylinder radius="0.02" length="0.01"/></geometry>
      <material name="tyre"/></visual>
    <collision><origin xyz="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="chassis"/><child link="right_wheel"/>
    <origin xyz="0 -0.045 0"/><axis xyz="0 1 0"/>
  </joint>
  <link name="top_plate">
    <inertial><origin xyz="0 0 0"/><mass value="0.01"/>
      <inertia ixx="8.33666667e-06" iyy="8.33666667e-06" izz="1.66666667e-05" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0"/><geometry><box size="0.1 0.1 0.002"/></geometry>
      <material name="plate"/></visual>
  </link>
  <joint name="top_plate_joint" type="fixed">
    <parent link="chassis"/><child link="top_plate"/><origin xyz="0 0 0.021"/>
  </joint>
</robot>
