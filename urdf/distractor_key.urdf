<?xml version="1.0"?>
<robot name="distractor_key">
  <material name="key"><color rgba="0.85 0.7 0.25 1"/></material>
  <link name="key">
    <inertial><origin xyz="0 0 0.002" rpy="0 0 0"/><mass value="0.05"/><inertia ixx="2.08333e-06" ixy="0" ixz="0" iyy="1.50667e-05" iyz="0" izz="1.70167e-05"/></inertial>
    <visual><origin xyz="0 0 0.002" rpy="0 0 0"/><geometry><box size="0.06 0.022 0.004"/></geometry><material name="key"/></visual>
    <collision><origin xyz="0 0 0.002" rpy="0 0 0"/><geometry><box size="0.06 0.022 0.004"/></geometry></collision>
    <visual><origin xyz="-0.04 0 0.002" rpy="0 0 0"/><geometry><cylinder radius="0.013" length="0.004"/></geometry><material name="key"/></visual>
    <collision><origin xyz="-0.04 0 0.002" rpy="0 0 0"/><geometry><cylinder radius="0.013" length="0.004"/></geometry></collision>
  </link>
</robot>
