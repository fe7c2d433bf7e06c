<?xml version="1.0"?>
<robot name="table">
  <material name="wood"><color rgba="0.62 0.47 0.32 1"/></material>
  <link name="table">
    <inertial><origin xyz="0.25 0 -0.02" rpy="0 0 0"/><mass value="10"/><inertia ixx="1.20133" ixy="0" ixz="0" iyy="0.834667" iyz="0" izz="2.03333"/></inertial>
    <visual><origin xyz="0.25 0 -0.02" rpy="0 0 0"/><geometry><box size="1 1.2 0.04"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0.25 0 -0.02" rpy="0 0 0"/><geometry><box size="1 1.2 0.04"/></geometry></collision>
  </link>
</robot>
