<?xml version="1.0"?>
<!-- One link module of rotor_arm.urdf.xacro: yaw + pitch joints from the parent link, the link,
     its gimbal (roll, pitch) at the link middle and its rotor; then the next module, or the
     end-effector frame "ee" at the tip of the last link. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="box_inertia" params="mass x y z">
    <inertial>
      <origin xyz="${x} ${y} ${z}" rpy="0 0 0"/>
      <mass value="${mass}"/>
      <inertia ixx="${mass * 1e-3}" ixy="0" ixz="0" iyy="${mass * 1e-3}" iyz="0" izz="${mass * 1e-3}"/>
    </inertial>
  </xacro:macro>

  <xacro:macro name="rotor_link_module" params="index parent offset">
    <link name="module${index}_yaw">
      <xacro:box_inertia mass="0.2" x="0" y="0" z="0"/>
    </link>
    <joint name="joint${index}_yaw" type="revolute">
      <parent link="${parent}"/>
      <child link="module${index}_yaw"/>
      <origin xyz="${offset} 0 0" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit lower="${-pi}" upper="${pi}" effort="60" velocity="10"/>
      <dynamics damping="0" friction="0"/>
    </joint>

    <link name="link${index}">
      <inertial>
        <origin xyz="${link_length / 2} 0 0" rpy="0 0 0"/>
        <mass value="${link_mass}"/>
        <inertia ixx="1e-4" ixy="0" ixz="0" iyy="${link_mass * link_length**2 / 12}" iyz="0"
                 izz="${link_mass * link_length**2 / 12}"/>
      </inertial>
    </link>
    <joint name="joint${index}_pitch" type="revolute">
      <parent link="module${index}_yaw"/>
      <child link="link${index}"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="${-pi / 2}" upper="${pi / 2}" effort="60" velocity="10"/>
    </joint>

    <!-- gimbal: roll about the link x, then pitch about the rolled y -->
    <link name="gimbal${index}_roll_module">
      <xacro:box_inertia mass="${gimbal_mass}" x="0" y="0" z="0"/>
    </link>
    <joint name="gimbal${index}_roll" type="revolute">
      <parent link="link${index}"/>
      <child link="gimbal${index}_roll_module"/>
      <origin xyz="${link_length / 2} 0 0" rpy="0 0 0"/>
      <axis xyz="1 0 0"/>
      <limit lower="${-pi / 2}" upper="${pi / 2}" effort="3" velocity="6"/>
    </joint>
    <link name="gimbal${index}_pitch_module">
      <xacro:box_inertia mass="${gimbal_mass}" x="0" y="0" z="0"/>
    </link>
    <joint name="gimbal${index}_pitch" type="revolute">
      <parent link="gimbal${index}_roll_module"/>
      <child link="gimbal${index}_pitch_module"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit lower="${-pi / 2}" upper="${pi / 2}" effort="3" velocity="6"/>
    </joint>

    <!-- rotor: odd rotors spin about +z, even ones about -z -->
    <link name="thrust${index}">
      <xacro:box_inertia mass="${propeller_mass}" x="0" y="0" z="0"/>
    </link>
    <joint name="rotor${index}" type="continuous">
      <parent link="gimbal${index}_pitch_module"/>
      <child link="thrust${index}"/>
      <origin xyz="0 0 ${rotor_height}" rpy="0 0 0"/>
      <axis xyz="0 0 ${1 if index % 2 else -1}"/>
      <limit lower="0" upper="${max_thrust}" effort="100" velocity="1000"/>
    </joint>
    <transmission name="rotor${index}_tran">
      <type>transmission_interface/SimpleTransmission</type>
      <joint name="rotor${index}"><hardwareInterface>RotorInterface</hardwareInterface></joint>
      <actuator name="rotor${index}"><mechanicalReduction>1</mechanicalReduction></actuator>
    </transmission>

    <xacro:if value="${index &lt; n_links}">
      <xacro:rotor_link_module index="${index + 1}" parent="link${index}" offset="${link_length}"/>
    </xacro:if>
    <xacro:unless value="${index &lt; n_links}">
      <link name="ee">
        <xacro:box_inertia mass="1e-6" x="0" y="0" z="0"/>
      </link>
      <joint name="ee_mount" type="fixed">
        <parent link="link${index}"/>
        <child link="ee"/>
        <origin xyz="${link_length} 0 0" rpy="0 0 0"/>
      </joint>
    </xacro:unless>
  </xacro:macro>
</robot>
