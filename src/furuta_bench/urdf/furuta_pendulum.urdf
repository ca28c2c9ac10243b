<?xml version="1.0"?>
<!-- Furuta pendulum for display (furuta_bench.display.pendulum_geometry, Table C.2);
     written by tools/write_urdf.py, do not edit by hand -->
<robot name="furuta_pendulum">
  <link name="base_link">
    <visual name="column">
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.2"/></geometry>
      <material name="column"><color rgba="0.5 0.5 0.55 1"/></material>
    </visual>
  </link>
  <link name="arm_link">
    <visual name="arm">
      <origin xyz="0.127 0 0" rpy="0 1.57079633 0"/>
      <geometry><cylinder radius="0.008" length="0.254"/></geometry>
      <material name="arm"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <inertial>
      <origin xyz="0.044 0 0" rpy="0 0 0"/>
      <mass value="0.165"/>
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="0.00108056"/>
    </inertial>
  </link>
  <link name="pendulum_link">
    <visual name="rod">
      <origin xyz="0 0 0.2105" rpy="0 0 0"/>
      <geometry><cylinder radius="0.005" length="0.421"/></geometry>
      <material name="rod"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <visual name="tip">
      <origin xyz="0 0 0.421" rpy="0 0 0"/>
      <geometry><sphere radius="0.015"/></geometry>
      <material name="tip"><color rgba="0.9 0.5 0.1 1"/></material>
    </visual>
    <inertial>
      <origin xyz="0 0 0.300714286" rpy="0 0 0"/>
      <mass value="0.035"/>
      <inertia ixx="0.00067520381" ixy="0" ixz="0" iyy="0.00067520381" iyz="0" izz="1e-09"/>
    </inertial>
  </link>
  <joint name="arm_joint" type="continuous">
    <parent link="base_link"/>
    <child link="arm_link"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="pendulum_joint" type="continuous">
    <parent link="arm_link"/>
    <child link="pendulum_link"/>
    <origin xyz="0.254 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
  </joint>
</robot>
