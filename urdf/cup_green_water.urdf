<?xml version="1.0"?>
<robot name="cup_green_water">
  <material name="cup"><color rgba="0.15 0.6 0.25 1"/></material>
  <material name="water"><color rgba="0.55 0.78 0.95 0.9"/></material>
  <link name="cup">
    <inertial><origin xyz="0 0 0.0266667" rpy="0 0 0"/><mass value="0.12"/><inertia ixx="0.00019075" ixy="0" ixz="0" iyy="0.00019075" iyz="0" izz="0.0002535"/></inertial>
    <visual><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.005"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.065" length="0.005"/></geometry></collision>
    <visual><origin xyz="0.063 0 0.04" rpy="0 0 0"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.063 0 0.04" rpy="0 0 0"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="0.0582044 0.0241091 0.04" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0582044 0.0241091 0.04" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="0.0445477 0.0445477 0.04" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0445477 0.0445477 0.04" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="0.0241091 0.0582044 0.04" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0241091 0.0582044 0.04" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="3.85764e-18 0.063 0.04" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="3.85764e-18 0.063 0.04" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-0.0241091 0.0582044 0.04" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0241091 0.0582044 0.04" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-0.0445477 0.0445477 0.04" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0445477 0.0445477 0.04" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-0.0582044 0.0241091 0.04" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0582044 0.0241091 0.04" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-0.063 7.71527e-18 0.04" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.063 7.71527e-18 0.04" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-0.0582044 -0.0241091 0.04" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0582044 -0.0241091 0.04" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-0.0445477 -0.0445477 0.04" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0445477 -0.0445477 0.04" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-0.0241091 -0.0582044 0.04" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0241091 -0.0582044 0.04" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="-1.15729e-17 -0.063 0.04" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-1.15729e-17 -0.063 0.04" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="0.0241091 -0.0582044 0.04" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0241091 -0.0582044 0.04" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="0.0445477 -0.0445477 0.04" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0445477 -0.0445477 0.04" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="0.0582044 -0.0241091 0.04" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0273907 0.08"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0582044 -0.0241091 0.04" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0273907 0.08"/></geometry></collision>
    <visual><origin xyz="0 0 0.045" rpy="0 0 0"/><geometry><cylinder radius="0.0605" length="0.006"/></geometry><material name="water"/></visual>
  </link>
</robot>
