<?xml version="1.0"?>
<!-- Differential-drive robot of dcji-pin (a small indoor platform, TurtleBot-sized).
     All lengths in m, masses in kg, inertias in kg m^2 (about the link's centre of mass).
     base_link sits on the ground, on the vertical through the middle of the wheel axle; the
       planar base joint (x, y, theta) is added by dcji_pin, not written here.
     Chassis: box 0.30 x 0.20 x 0.08, m = 4.0, centre 0.04 ahead of the axle and 0.07 above the
       ground (bottom 0.03 above it): Ixx = m (b^2 + h^2)/12, Iyy = m (a^2 + h^2)/12,
       Izz = m (a^2 + b^2)/12 with (a, b, h) = (0.30, 0.20, 0.08).
     Drive wheels: continuous joints left_wheel_joint / right_wheel_joint, axis +y (a positive
       speed drives the robot forward), radius rho = 0.05, width w = 0.025, centres at
       y = +-0.13 (track 2b = 0.26) and z = rho; m = 0.3, I_spin = m rho^2/2,
       I_other = m (3 rho^2 + w^2)/12.
     Caster: a passive ball (fixed joint: no constraint), radius 0.02, m = 0.05, I = 2/5 m r^2,
       centre 0.15 ahead of the axle, touching the ground. -->
<robot name="diff_drive">
  <material name="chassis_teal"><color rgba="0.1 0.55 0.6 1"/></material>
  <material name="deck_white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="wheel_black"><color rgba="0.08 0.08 0.08 1"/></material>
  <material name="hub_grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="caster_steel"><color rgba="0.75 0.75 0.8 1"/></material>

  <link name="base_link"/>

  <joint name="chassis_joint" type="fixed">
    <parent link="base_link"/><child link="chassis"/><origin xyz="0.04 0 0.07" rpy="0 0 0"/>
  </joint>
  <link name="chassis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.015466666666666667" ixy="0" ixz="0" iyy="0.032133333333333334" iyz="0" izz="0.043333333333333335"/>
    </inertial>
    <visual name="body">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.30 0.20 0.08"/></geometry>
      <material name="chassis_teal"/>
    </visual>
    <visual name="deck">
      <origin xyz="0 0 0.043" rpy="0 0 0"/>
      <geometry><box size="0.28 0.18 0.006"/></geometry>
      <material name="deck_white"/>
    </visual>
    <visual name="heading_mark">
      <origin xyz="0.11 0 0.048" rpy="0 0 0"/>
      <geometry><box size="0.05 0.02 0.004"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.30 0.20 0.08"/></geometry>
    </collision>
  </link>

  <joint name="left_wheel_joint" type="continuous">
    <parent link="chassis"/><child link="left_wheel"/><origin xyz="-0.04 0.13 -0.02" rpy="0 0 0"/>
    <axis xyz="0 1 0"/><limit effort="2.0" velocity="20.0"/>
  </joint>
  <link name="left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000203125" ixy="0" ixz="0" iyy="0.000375" iyz="0" izz="0.000203125"/>
    </inertial>
    <visual name="tyre">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <visual name="hub">
      <origin xyz="0 0.0135 0.02" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.008" length="0.002"/></geometry>
      <material name="hub_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
    </collision>
  </link>

  <joint name="right_wheel_joint" type="continuous">
    <parent link="chassis"/><child link="right_wheel"/><origin xyz="-0.04 -0.13 -0.02" rpy="0 0 0"/>
    <axis xyz="0 1 0"/><limit effort="2.0" velocity="20.0"/>
  </joint>
  <link name="right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.000203125" ixy="0" ixz="0" iyy="0.000375" iyz="0" izz="0.000203125"/>
    </inertial>
    <visual name="tyre">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
      <material name="wheel_black"/>
    </visual>
    <visual name="hub">
      <origin xyz="0 -0.0135 0.02" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.008" length="0.002"/></geometry>
      <material name="hub_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.025"/></geometry>
    </collision>
  </link>

  <joint name="caster_joint" type="fixed">
    <parent link="chassis"/><child link="caster"/><origin xyz="0.11 0 -0.05" rpy="0 0 0"/>
  </joint>
  <link name="caster">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="8e-06" ixy="0" ixz="0" iyy="8e-06" iyz="0" izz="8e-06"/>
    </inertial>
    <visual name="ball">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="caster_steel"/>
    </visual>
    <visual name="mount">
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.022" length="0.01"/></geometry>
      <material name="hub_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.02"/></geometry>
    </collision>
  </link>
</robot>
