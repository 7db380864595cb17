<?xml version="1.0"?>
<!-- A fixed-root rotor-distributed arm in the jsk_aerial_robot convention (test robot of dynarm):
     N links, each on a yaw + pitch joint module, each carrying a 2-DoF gimbal (roll about the
     link x, then pitch) and a rotor: continuous joint rotorI (child link thrustI) whose
     <limit lower upper> is the thrust range [N] and whose axis sign is the spin direction. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="rotor_arm">
  <xacro:arg name="n_links" default="3"/>
  <xacro:arg name="link_length" default="0.5"/>
  <xacro:arg name="max_thrust" default="30"/>

  <xacro:property name="n_links" value="$(arg n_links)"/>
  <xacro:property name="link_length" value="$(arg link_length)"/>
  <xacro:property name="max_thrust" value="$(arg max_thrust)"/>
  <xacro:property name="link_mass" value="0.6"/>
  <xacro:property name="gimbal_mass" value="0.08"/>
  <xacro:property name="propeller_mass" value="0.05"/>
  <xacro:property name="rotor_height" value="0.03"/>  <!-- rotor plane above the gimbal axes [m] -->

  <xacro:include filename="rotor_link_module.xacro"/>

  <!-- the root joint module, fixed to the world -->
  <link name="root">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://rotor_arm/meshes/root.stl"/></geometry>
    </visual>
  </link>

  <xacro:rotor_link_module index="1" parent="root" offset="0"/>
</robot>
