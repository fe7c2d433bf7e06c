<?xml version="1.0"?>
<robot name="cup_yellow">
  <material name="cup"><color rgba="0.95 0.8 0.15 1"/></material>
  <link name="cup">
    <inertial><origin xyz="0 0 0.035" rpy="0 0 0"/><mass value="0.12"/><inertia ixx="0.00021825" ixy="0" ixz="0" iyy="0.00021825" iyz="0" izz="0.000216"/></inertial>
    <visual><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.005"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.005"/></geometry></collision>
    <visual><origin xyz="0.058 0 0.0525" rpy="0 0 0"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.058 0 0.0525" rpy="0 0 0"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="0.053585 0.0221956 0.0525" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.053585 0.0221956 0.0525" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="0.0410122 0.0410122 0.0525" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0410122 0.0410122 0.0525" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="0.0221956 0.053585 0.0525" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0221956 0.053585 0.0525" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="3.55148e-18 0.058 0.0525" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="3.55148e-18 0.058 0.0525" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-0.0221956 0.053585 0.0525" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0221956 0.053585 0.0525" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-0.0410122 0.0410122 0.0525" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0410122 0.0410122 0.0525" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-0.053585 0.0221956 0.0525" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.053585 0.0221956 0.0525" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-0.058 7.10295e-18 0.0525" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.058 7.10295e-18 0.0525" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-0.053585 -0.0221956 0.0525" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.053585 -0.0221956 0.0525" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-0.0410122 -0.0410122 0.0525" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0410122 -0.0410122 0.0525" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-0.0221956 -0.053585 0.0525" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0221956 -0.053585 0.0525" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="-1.06544e-17 -0.058 0.0525" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-1.06544e-17 -0.058 0.0525" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="0.0221956 -0.053585 0.0525" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0221956 -0.053585 0.0525" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="0.0410122 -0.0410122 0.0525" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0410122 -0.0410122 0.0525" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
    <visual><origin xyz="0.053585 -0.0221956 0.0525" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0252837 0.105"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.053585 -0.0221956 0.0525" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0252837 0.105"/></geometry></collision>
  </link>
</robot>
