<?xml version="1.0"?>
<robot name="so101_arm">
  <material name="servo"><color rgba="0.12 0.12 0.14 1"/></material>
  <material name="shell"><color rgba="0.95 0.55 0.1 1"/></material>
  <link name="base">
    <inertial><origin xyz="0 0 0.0312" rpy="0 0 0"/><mass value="0.4"/><inertia ixx="0.000332292" ixy="0" ixz="0" iyy="0.000332292" iyz="0" izz="0.000405"/></inertial>
    <visual><origin xyz="0 0 0.0312" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.0624"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0 0 0.0312" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.0624"/></geometry></collision>
  </link>
  <link name="shoulder">
    <inertial><origin xyz="0.015 0 0.027" rpy="0 0 0"/><mass value="0.09"/><inertia ixx="3.75e-05" ixy="0" ixz="0" iyy="4.575e-05" iyz="0" izz="4.575e-05"/></inertial>
    <visual><origin xyz="0.015 0 0.027" rpy="0 0 0"/><geometry><box size="0.06 0.05 0.05"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0.015 0 0.027" rpy="0 0 0"/><geometry><box size="0.06 0.05 0.05"/></geometry></collision>
  </link>
  <link name="upper_arm">
    <inertial><origin xyz="0.014 0 0.0563" rpy="0 0 0"/><mass value="0.09"/><inertia ixx="0.000126375" ixy="0" ixz="0" iyy="0.000123937" iyz="0" izz="1.59375e-05"/></inertial>
    <visual><origin xyz="0.014 0 0.0563" rpy="0 0.243724 0"/><geometry><box size="0.03 0.035 0.125"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="0.014 0 0.0563" rpy="0 0.243724 0"/><geometry><box size="0.03 0.035 0.125"/></geometry></collision>
  </link>
  <link name="lower_arm">
    <inertial><origin xyz="0.0675 0 0.0026" rpy="0 0 0"/><mass value="0.09"/><inertia ixx="1.35e-05" ixy="0" ixz="0" iyy="0.00015375" iyz="0" izz="0.00015375"/></inertial>
    <visual><origin xyz="0.0675 0 0.0026" rpy="0 0 0"/><geometry><box size="0.14 0.03 0.03"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="0.0675 0 0.0026" rpy="0 0 0"/><geometry><box size="0.14 0.03 0.03"/></geometry></collision>
  </link>
  <link name="wrist">
    <inertial><origin xyz="0.03 0 0" rpy="0 0 0"/><mass value="0.09"/><inertia ixx="1.35e-05" ixy="0" ixz="0" iyy="3.46575e-05" iyz="0" izz="3.46575e-05"/></inertial>
    <visual><origin xyz="0.03 0 0" rpy="0 0 0"/><geometry><box size="0.061 0.03 0.03"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0.03 0 0" rpy="0 0 0"/><geometry><box size="0.061 0.03 0.03"/></geometry></collision>
  </link>
  <link name="gripper">
    <inertial><origin xyz="0.03 0 0" rpy="0 0 0"/><mass value="0.09"/><inertia ixx="2.79375e-05" ixy="0" ixz="0" iyy="3.61875e-05" iyz="0" izz="4.575e-05"/></inertial>
    <visual><origin xyz="0.012 0 0" rpy="0 0 0"/><geometry><box size="0.024 0.05 0.035"/></geometry><material name="servo"/></visual>
    <collision><origin xyz="0.012 0 0" rpy="0 0 0"/><geometry><box size="0.024 0.05 0.035"/></geometry></collision>
    <visual><origin xyz="0.0635 -0.0105 0" rpy="0 0 0"/><geometry><box size="0.079 0.008 0.02"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="0.0635 -0.0105 0" rpy="0 0 0"/><geometry><box size="0.079 0.008 0.02"/></geometry></collision>
  </link>
  <link name="jaw">
    <inertial><origin xyz="0.0395 -0.0055 0" rpy="0 0 0"/><mass value="0.08"/><inertia ixx="3.09333e-06" ixy="0" ixz="0" iyy="4.42733e-05" iyz="0" izz="4.20333e-05"/></inertial>
    <visual><origin xyz="0.0395 -0.0055 0" rpy="0 0 0"/><geometry><box size="0.079 0.008 0.02"/></geometry><material name="shell"/></visual>
    <collision><origin xyz="0.0395 -0.0055 0" rpy="0 0 0"/><geometry><box size="0.079 0.008 0.02"/></geometry></collision>
  </link>
  <link name="tcp">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.001"/><inertia ixx="1e-08" ixy="0" ixz="0" iyy="1e-08" iyz="0" izz="1e-08"/></inertial>
  </link>
  <joint name="shoulder_pan" type="revolute">
    <parent link="base"/><child link="shoulder"/>
    <origin xyz="0 0 0.0624" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.92" upper="1.92" effort="2.9" velocity="4.7"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <joint name="shoulder_lift" type="revolute">
    <parent link="shoulder"/><child link="upper_arm"/>
    <origin xyz="0.0304 0 0.0542" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.745" upper="1.745" effort="2.9" velocity="4.7"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <joint name="elbow_flex" type="revolute">
    <parent link="upper_arm"/><child link="lower_arm"/>
    <origin xyz="0.028 0 0.1126" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.69" upper="1.69" effort="2.9" velocity="4.7"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <joint name="wrist_flex" type="revolute">
    <parent link="lower_arm"/><child link="wrist"/>
    <origin xyz="0.1349 0 0.0052" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.658" upper="1.658" effort="2.9" velocity="4.7"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <joint name="wrist_roll" type="revolute">
    <parent link="wrist"/><child link="gripper"/>
    <origin xyz="0.0611 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.79" upper="2.79" effort="2.9" velocity="4.7"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <joint name="gripper" type="revolute">
    <parent link="gripper"/><child link="jaw"/>
    <origin xyz="0.024 0.016 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.175" upper="1.745" effort="2.9" velocity="4.7"/>
    <dynamics damping="0.05" friction="0.0"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="gripper"/><child link="tcp"/>
    <origin xyz="0.098 0 0" rpy="0 0 0"/>
  </joint>
</robot>
