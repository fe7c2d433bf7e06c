<?xml version="1.0"?>
<robot name="spoon_silver">
  <material name="spoon"><color rgba="0.78 0.78 0.82 1"/></material>
  <link name="spoon">
    <inertial><origin xyz="0.01 0 0" rpy="0 0 0"/><mass value="0.03"/><inertia ixx="2.92e-06" ixy="0" ixz="0" iyy="4.06825e-05" iyz="0" izz="4.28825e-05"/></inertial>
    <visual><origin xyz="-0.0025 0 0" rpy="0 0 0"/><geometry><box size="0.095 0.012 0.012"/></geometry><material name="spoon"/></visual>
    <collision><origin xyz="-0.0025 0 0" rpy="0 0 0"/><geometry><box size="0.095 0.012 0.012"/></geometry></collision>
    <visual><origin xyz="0.062 0 -0.002" rpy="0 0 0"/><geometry><cylinder radius="0.016" length="0.008"/></geometry><material name="spoon"/></visual>
    <collision><origin xyz="0.062 0 -0.002" rpy="0 0 0"/><geometry><cylinder radius="0.016" length="0.008"/></geometry></collision>
  </link>
</robot>
