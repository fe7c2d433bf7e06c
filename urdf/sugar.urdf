<?xml version="1.0"?>
<robot name="sugar">
  <material name="sugar"><color rgba="0.97 0.97 0.93 1"/></material>
  <link name="sugar">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.005"/><inertia ixx="2.7e-07" ixy="0" ixz="0" iyy="2.7e-07" iyz="0" izz="2.7e-07"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.018 0.018 0.018"/></geometry><material name="sugar"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="0.018 0.018 0.018"/></geometry></collision>
    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/><rolling_friction value="0.0002"/></contact>
  </link>
</robot>
