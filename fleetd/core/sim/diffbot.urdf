<?xml version="1.0"?>
<!-- A turtlebot3-burger-like differential-drive robot built from primitive shapes.
     base_link sits at wheel-axle height (0.033 m); x forward, y left, z up (REP-103).
     Wheel radius 0.033 m, separation 0.160 m, body radius 0.100 m (footprint ~0.105 m). -->
<robot name="diffbot">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0050" ixy="0" ixz="0" iyy="0.0050" iyz="0" izz="0.0050"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.072"/>
      <geometry><cylinder radius="0.100" length="0.120"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.072"/>
      <geometry><cylinder radius="0.100" length="0.120"/></geometry>
    </collision>
  </link>
  <link name="wheel_left_link">
    <inertial>
      <mass value="0.08"/>
      <inertia ixx="0.00003" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00003"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.033" length="0.018"/></geometry>
    </collision>
  </link>
  <link name="wheel_right_link">
    <inertial>
      <mass value="0.08"/>
      <inertia ixx="0.00003" ixy="0" ixz="0" iyy="0.00005" iyz="0" izz="0.00003"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.033" length="0.018"/></geometry>
    </collision>
  </link>
  <link name="caster_link">
    <inertial>
      <mass value="0.02"/>
      <inertia ixx="0.000005" ixy="0" ixz="0" iyy="0.000005" iyz="0" izz="0.000005"/>
    </inertial>
    <collision>
      <geometry><sphere radius="0.033"/></geometry>
    </collision>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.080 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <origin xyz="0 -0.080 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="caster_link"/>
    <origin xyz="-0.075 0 0"/>
  </joint>
</robot>
