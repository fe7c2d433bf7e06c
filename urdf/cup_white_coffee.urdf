<?xml version="1.0"?>
<robot name="cup_white_coffee">
  <material name="cup"><color rgba="0.93 0.93 0.9 1"/></material>
  <material name="coffee"><color rgba="0.25 0.13 0.05 1"/></material>
  <link name="cup">
    <inertial><origin xyz="0 0 0.025" rpy="0 0 0"/><mass value="0.12"/><inertia ixx="0.000117" ixy="0" ixz="0" iyy="0.000117" iyz="0" izz="0.0001215"/></inertial>
    <visual><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.005"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0 0 0.0025" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.005"/></geometry></collision>
    <visual><origin xyz="0.043 0 0.0375" rpy="0 0 0"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.043 0 0.0375" rpy="0 0 0"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="0.0397268 0.0164554 0.0375" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0397268 0.0164554 0.0375" rpy="0 0 0.392699"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="0.0304056 0.0304056 0.0375" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0304056 0.0304056 0.0375" rpy="0 0 0.785398"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="0.0164554 0.0397268 0.0375" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0164554 0.0397268 0.0375" rpy="0 0 1.1781"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="2.63299e-18 0.043 0.0375" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="2.63299e-18 0.043 0.0375" rpy="0 0 1.5708"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-0.0164554 0.0397268 0.0375" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0164554 0.0397268 0.0375" rpy="0 0 1.9635"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-0.0304056 0.0304056 0.0375" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0304056 0.0304056 0.0375" rpy="0 0 2.35619"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-0.0397268 0.0164554 0.0375" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0397268 0.0164554 0.0375" rpy="0 0 2.74889"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-0.043 5.26598e-18 0.0375" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.043 5.26598e-18 0.0375" rpy="0 0 3.14159"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-0.0397268 -0.0164554 0.0375" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0397268 -0.0164554 0.0375" rpy="0 0 3.53429"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-0.0304056 -0.0304056 0.0375" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0304056 -0.0304056 0.0375" rpy="0 0 3.92699"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-0.0164554 -0.0397268 0.0375" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-0.0164554 -0.0397268 0.0375" rpy="0 0 4.31969"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="-7.89897e-18 -0.043 0.0375" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="-7.89897e-18 -0.043 0.0375" rpy="0 0 4.71239"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="0.0164554 -0.0397268 0.0375" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0164554 -0.0397268 0.0375" rpy="0 0 5.10509"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="0.0304056 -0.0304056 0.0375" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0304056 -0.0304056 0.0375" rpy="0 0 5.49779"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="0.0397268 -0.0164554 0.0375" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0189628 0.075"/></geometry><material name="cup"/></visual>
    <collision><origin xyz="0.0397268 -0.0164554 0.0375" rpy="0 0 5.89049"/><geometry><box size="0.004 0.0189628 0.075"/></geometry></collision>
    <visual><origin xyz="0 0 0.042" rpy="0 0 0"/><geometry><cylinder radius="0.0405" length="0.006"/></geometry><material name="coffee"/></visual>
  </link>
</robot>
