<?xml version="1.0"?>
<robot name="saucer_blue">
  <material name="saucer"><color rgba="0.3 0.45 0.75 1"/></material>
  <link name="saucer">
    <inertial><origin xyz="0 0 0.004" rpy="0 0 0"/><mass value="0.15"/><inertia ixx="0.00030455" ixy="0" ixz="0" iyy="0.00030455" iyz="0" izz="0.0006075"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.008"/></geometry><material name="saucer"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><cylinder radius="0.09" length="0.008"/></geometry></collision>
  </link>
</robot>
