<?xml version="1.0"?>
<robot name="cup_blue_water">
  <material name="cup"><color rgba="0.15 0.3 0.8 1"/></material>
  <material name="water"><color rgba="0.55 0.78 0.95 0.9"/></material>
  <link name="cup">
    <inertial><origin xyz="0 0 0.0283333" rpy="0 0 0"/><mass value="0.12"/><inertia ixx="0.000163" ixy="0" ixz="0" iyy="0.000163" iyz="0" izz="0.0001815"/></inertial>
    <visual><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.005"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.005"/></geometry></collision>
    <visual><origin xyz="0.053 0 0.0425" rpy="0 0 0"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.053 0 0.0425" rpy="0 0 0"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="0.0489656 0.0202822 0.0425" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0489656 0.0202822 0.0425" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="0.0374767 0.0374767 0.0425" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0374767 0.0374767 0.0425" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="0.0202822 0.0489656 0.0425" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0202822 0.0489656 0.0425" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="3.24531e-18 0.053 0.0425" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="3.24531e-18 0.053 0.0425" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-0.0202822 0.0489656 0.0425" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0202822 0.0489656 0.0425" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-0.0374767 0.0374767 0.0425" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0374767 0.0374767 0.0425" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-0.0489656 0.0202822 0.0425" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0489656 0.0202822 0.0425" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-0.053 6.49063e-18 0.0425" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.053 6.49063e-18 0.0425" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-0.0489656 -0.0202822 0.0425" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0489656 -0.0202822 0.0425" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-0.0374767 -0.0374767 0.0425" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0374767 -0.0374767 0.0425" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-0.0202822 -0.0489656 0.0425" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0202822 -0.0489656 0.0425" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="-9.73594e-18 -0.053 0.0425" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-9.73594e-18 -0.053 0.0425" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="0.0202822 -0.0489656 0.0425" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0202822 -0.0489656 0.0425" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="0.0374767 -0.0374767 0.0425" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0374767 -0.0374767 0.0425" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="0.0489656 -0.0202822 0.0425" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0231767 0.085"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0489656 -0.0202822 0.0425" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0231767 0.085"/></geometry></collision>
    <visual><origin xyz="0 0 0.048" rpy="0 0 0"/><geometry><cylinder radius="0.0505" length="0.006"/></geometry><material name="water"/></visual>
  </link>
</robot>
