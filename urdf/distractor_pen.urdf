<?xml version="1.0"?>
<robot name="distractor_pen">
  <material name="pen"><color rgba="0.1 0.25 0.75 1"/></material>
  <link name="pen">
    <inertial><origin xyz="0 0 0.0055" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="1.00833e-06" ixy="0" ixz="0" iyy="8.21708e-05" iyz="0" izz="8.21708e-05"/></inertial>
    <visual><origin xyz="0 0 0.0055" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0055" length="0.14"/></geometry><material name="pen"/></visual>
    <collision><origin xyz="0 0 0.0055" rpy="0 1.5708 0"/><geometry><cylinder radius="0.0055" length="0.14"/></geometry></collision>
  </link>
</robot>
