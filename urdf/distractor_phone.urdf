<?xml version="1.0"?>
<robot name="distractor_phone">
  <material name="phone"><color rgba="0.05 0.05 0.07 1"/></material>
  <link name="phone">
    <inertial><origin xyz="0 0 0.0045" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="2.3775e-05" ixy="0" ixz="0" iyy="9.40875e-05" iyz="0" izz="0.000117187"/></inertial>
    <visual><origin xyz="0 0 0.0045" rpy="0 0 0"/><geometry><box size="0.15 0.075 0.009"/></geometry><material name="phone"/></visual>
    <collision><origin xyz="0 0 0.0045" rpy="0 0 0"/><geometry><box size="0.15 0.075 0.009"/></geometry></collision>
  </link>
</robot>
