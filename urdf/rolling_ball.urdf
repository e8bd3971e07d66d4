<?xml version="1.0"?>
<!-- The rolling ball of dcji-pin (the plate-ball system): a solid sphere of radius
     rho = 0.1 m and mass m = 1.0 kg, I = 2/5 m rho^2 = 0.004 kg m^2 about every axis through
     its centre. The link's origin is the ball's centre, the centre of rotation of the base
     that dcji-pin adds (robot.root = "xy_spherical" in models/rolling_ball.toml: x, y and a
     spherical joint, placed rho above the plane); it is not written here.
     Visual only (no mass): three great circles, red about the ball's x axis, green about y,
     blue about z, and a black dot on +x, so that a view shows the ball turn. -->
<robot name="rolling_ball">
  <material name="ball_white"><color rgba="0.93 0.93 0.9 1"/></material>
  <material name="band_red"><color rgba="0.85 0.15 0.15 1"/></material>
  <material name="band_green"><color rgba="0.15 0.65 0.2 1"/></material>
  <material name="band_blue"><color rgba="0.15 0.3 0.85 1"/></material>
  <material name="dot_black"><color rgba="0.05 0.05 0.05 1"/></material>

  <link name="ball">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.004" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
      <material name="ball_white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.1"/></geometry>
    </collision>
  </link>

  <joint name="band_x_joint" type="fixed">
    <parent link="ball"/><child link="band_x"/><origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="band_x">
    <visual><geometry><cylinder radius="0.1015" length="0.012"/></geometry>
      <material name="band_red"/></visual>
  </link>
  <joint name="band_y_joint" type="fixed">
    <parent link="ball"/><child link="band_y"/><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <link name="band_y">
    <visual><geometry><cylinder radius="0.1015" length="0.012"/></geometry>
      <material name="band_green"/></visual>
  </link>
  <joint name="band_z_joint" type="fixed">
    <parent link="ball"/><child link="band_z"/><origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="band_z">
    <visual><geometry><cylinder radius="0.1015" length="0.012"/></geometry>
      <material name="band_blue"/></visual>
  </link>
  <joint name="dot_joint" type="fixed">
    <parent link="ball"/><child link="dot"/><origin xyz="0.1 0 0" rpy="0 0 0"/>
  </joint>
  <link name="dot">
    <visual><geometry><sphere radius="0.025"/></geometry><material name="dot_black"/></visual>
  </link>
</robot>
