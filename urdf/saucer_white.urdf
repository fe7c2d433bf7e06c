<?xml version="1.0"?>
<robot name="saucer_white">
  <material name="saucer"><color rgba="0.92 0.92 0.95 1"/></material>
  <link name="saucer">
    <inertial><origin xyz="0 0 0.004" rpy="0 0 0"/><mass value="0.15"/><inertia ixx="0.0002408" ixy="0" ixz="0" iyy="0.0002408" iyz="0" izz="0.00048"/></inertial>
    <visual><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.008"/></geometry><material name="saucer"/></visual>
    <collision><origin xyz="0 0 0.004" rpy="0 0 0"/><geometry><cylinder radius="0.08" length="0.008"/></geometry></collision>
  </link>
</robot>
