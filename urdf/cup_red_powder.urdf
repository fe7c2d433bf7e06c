<?xml version="1.0"?>
<robot name="cup_red_powder">
  <material name="cup"><color rgba="0.8 0.12 0.12 1"/></material>
  <material name="powder"><color rgba="0.36 0.22 0.1 1"/></material>
  <link name="cup">
    <inertial><origin xyz="0 0 0.0316667" rpy="0 0 0"/><mass value="0.12"/><inertia ixx="0.00016525" ixy="0" ixz="0" iyy="0.00016525" iyz="0" izz="0.00015"/></inertial>
    <visual><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.005"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.005"/></geometry></collision>
    <visual><origin xyz="0.048 0 0.0475" rpy="0 0 0"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.048 0 0.0475" rpy="0 0 0"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="0.0443462 0.0183688 0.0475" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0443462 0.0183688 0.0475" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="0.0339411 0.0339411 0.0475" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0339411 0.0339411 0.0475" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="0.0183688 0.0443462 0.0475" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0183688 0.0443462 0.0475" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="2.93915e-18 0.048 0.0475" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="2.93915e-18 0.048 0.0475" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-0.0183688 0.0443462 0.0475" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0183688 0.0443462 0.0475" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-0.0339411 0.0339411 0.0475" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0339411 0.0339411 0.0475" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-0.0443462 0.0183688 0.0475" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0443462 0.0183688 0.0475" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-0.048 5.8783e-18 0.0475" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.048 5.8783e-18 0.0475" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-0.0443462 -0.0183688 0.0475" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0443462 -0.0183688 0.0475" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-0.0339411 -0.0339411 0.0475" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0339411 -0.0339411 0.0475" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-0.0183688 -0.0443462 0.0475" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0183688 -0.0443462 0.0475" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="-8.81746e-18 -0.048 0.0475" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-8.81746e-18 -0.048 0.0475" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="0.0183688 -0.0443462 0.0475" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0183688 -0.0443462 0.0475" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="0.0339411 -0.0339411 0.0475" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0339411 -0.0339411 0.0475" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="0.0443462 -0.0183688 0.0475" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0210698 0.095"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0443462 -0.0183688 0.0475" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0210698 0.095"/></geometry></collision>
    <visual><origin xyz="0 0 0.01125" rpy="0 0 0"/><geometry><cylinder radius="0.0455" length="0.006"/></geometry><material name="powder"/></visual>
  </link>
</robot>
