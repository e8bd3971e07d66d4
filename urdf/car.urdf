<?xml version="1.0"?>
<!-- Kinematic car of dcji-pin: rear-wheel drive, one steered front axle (the bicycle model),
     about 1:10 scale. All lengths in m, masses in kg, inertias in kg m^2 (about the link's
     centre of mass), angles in rad.
     The base is the URDF's own planar root joint base_joint (world -> base_link); dcji-pin maps
       it onto its base coordinates x, y, theta (nq = nv = 3, not Pinocchio's planar nq = 4).
     base_link: on the ground, under the middle of the rear axle, x forward. The rear wheels
       are fixed to it (no spin joint: the model is kinematic, the input is the rear axle's
       forward speed v).
     Wheelbase L = 0.32 (rear axle to front axle), track 0.26, wheel radius 0.05, width 0.03.
     steering: revolute about z at the front axle's middle, limits +-0.5 rad (28.6 deg); its
       child front_axle carries both front wheels (one steering angle: the bicycle model).
     Chassis: box 0.44 x 0.22 x 0.08, m = 3.0, centre (0.16, 0, 0.09):
       Ixx = m (b^2 + h^2)/12, Iyy = m (a^2 + h^2)/12, Izz = m (a^2 + b^2)/12, (a, b, h) =
       (0.44, 0.22, 0.08). Wheels: m = 0.2, I_axle = m r^2/2 = 0.00025,
       I_other = m (3 r^2 + w^2)/12 = 0.00014. front_axle: m = 0.1, a thin bar 0.2 long
       (Izz = Iyy = m l^2/12 = 0.00033333, Ixx = 1e-5). -->
<robot name="car">
  <material name="body_red"><color rgba="0.8 0.15 0.12 1"/></material>
  <material name="wheel_black"><color rgba="0.08 0.08 0.08 1"/></material>
  <material name="axle_grey"><color rgba="0.55 0.55 0.55 1"/></material>

  <link name="world"/>
  <joint name="base_joint" type="planar">
    <parent link="world"/><child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="base_link"/>

  <joint name="chassis_joint" type="fixed">
    <parent link="base_link"/><child link="chassis"/><origin xyz="0.16 0 0.09" rpy="0 0 0"/>
  </joint>
  <link name="chassis">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0137" ixy="0" ixz="0" iyy="0.0500" iyz="0" izz="0.0605"/>
    </inertial>
    <visual name="body">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.44 0.22 0.08"/></geometry>
      <material name="body_red"/>
    </visual>
    <visual name="cabin">
      <origin xyz="-0.03 0 0.07" rpy="0 0 0"/>
      <geometry><box size="0.2 0.18 0.06"/></geometry>
      <material name="axle_grey"/>
    </visual>
  </link>

  <joint name="rear_left_wheel_joint" type="fixed">
    <parent link="base_link"/><child link="rear_left_wheel"/><origin xyz="0 0.13 0.05" rpy="0 0 0"/>
  </joint>
  <link name="rear_left_wheel">
    <inertial><mass value="0.2"/><inertia ixx="0.00014" ixy="0" ixz="0" iyy="0.00025" iyz="0" izz="0.00014"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="wheel_black"/></visual>
  </link>
  <joint name="rear_right_wheel_joint" type="fixed">
    <parent link="base_link"/><child link="rear_right_wheel"/><origin xyz="0 -0.13 0.05" rpy="0 0 0"/>
  </joint>
  <link name="rear_right_wheel">
    <inertial><mass value="0.2"/><inertia ixx="0.00014" ixy="0" ixz="0" iyy="0.00025" iyz="0" izz="0.00014"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="wheel_black"/></visual>
  </link>

  <joint name="steering" type="revolute">
    <parent link="base_link"/><child link="front_axle"/><origin xyz="0.32 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="0.5" effort="1.0" velocity="2.0"/>
  </joint>
  <link name="front_axle">
    <inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="0.1"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00033333" iyz="0" izz="0.00033333"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.006" length="0.2"/></geometry><material name="axle_grey"/></visual>
  </link>
  <joint name="front_left_wheel_joint" type="fixed">
    <parent link="front_axle"/><child link="front_left_wheel"/><origin xyz="0 0.13 0.05" rpy="0 0 0"/>
  </joint>
  <link name="front_left_wheel">
    <inertial><mass value="0.2"/><inertia ixx="0.00014" ixy="0" ixz="0" iyy="0.00025" iyz="0" izz="0.00014"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="wheel_black"/></visual>
  </link>
  <joint name="front_right_wheel_joint" type="fixed">
    <parent link="front_axle"/><child link="front_right_wheel"/><origin xyz="0 -0.13 0.05" rpy="0 0 0"/>
  </joint>
  <link name="front_right_wheel">
    <inertial><mass value="0.2"/><inertia ixx="0.00014" ixy="0" ixz="0" iyy="0.00025" iyz="0" izz="0.00014"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.05" length="0.03"/></geometry><material name="wheel_black"/></visual>
  </link>
</robot>
