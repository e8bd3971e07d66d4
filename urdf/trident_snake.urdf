<?xml version="1.0"?>
<!-- Trident snake of Ratajczak & Tchon (2017), section 5.
     Numbers from the paper; the derived inertias are written out (see README).
     Body: equilateral triangle, circumradius r = 0.12 m, m0 = 0.52 kg, I0 = m0 r^2/4.
     Motors: point masses mm = 0.055 kg at the vertices, alpha = (-2pi/3, 0, 2pi/3).
     Links: uniform rods, l = 0.12 m, ml = 0.07 kg, hinged at the vertices; phi = 0 is radially outward.
     Wheels: passive, mw = 0.03 kg, rw = 0.02 m, width d = 0.01 m, I0w = mw (3 rw^2 + d^2)/12 about the vertical.
     Wheel frames wheel_i: x = rolling direction (along the link), y = no-slip (lateral) direction, z = up.
     base_link sits on the ground; the planar base joint (x, y, theta) is added by dcji_pin, not written here. -->
<robot name="trident_snake">
  <material name="body_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="motor_grey"><color rgba="0.3 0.3 0.3 1"/></material>
  <material name="link_orange"><color rgba="0.95 0.5 0.1 1"/></material>
  <material name="wheel_black"><color rgba="0.1 0.1 0.1 1"/></material>
  <link name="base_link"/>
  <joint name="body_joint" type="fixed">
    <parent link="base_link"/><child link="body"/><origin xyz="0 0 0.02" rpy="0 0 0"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.52"/>
      <inertia ixx="0.0009359999999999999" ixy="0" ixz="0" iyy="0.0009359999999999999" iyz="0" izz="0.0018719999999999997"/>
    </inertial>
    <visual name="edge_1"><origin xyz="0.030000000000000013 -0.05196152422706632 0" rpy="0 0 0.5235987755982989"/><geometry><box size="0.20784609690826525 0.012 0.012"/></geometry><material name="body_blue"/></visual>
    <visual name="edge_2"><origin xyz="0.030000000000000013 0.05196152422706632 0" rpy="0 0 2.6179938779914944"/><geometry><box size="0.20784609690826525 0.012 0.012"/></geometry><material name="body_blue"/></visual>
    <visual name="edge_3"><origin xyz="-0.05999999999999997 0 0" rpy="0 0 -1.5707963267948966"/><geometry><box size="0.20784609690826525 0.012 0.012"/></geometry><material name="body_blue"/></visual>
    <visual name="plate"><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.006"/></geometry><material name="body_blue"/></visual>
  </link>
  <joint name="motor_1_joint" type="fixed">
    <parent link="body"/><child link="motor_1"/><origin xyz="-0.05999999999999997 -0.10392304845413264 0" rpy="0 0 -2.0943951023931953"/>
  </joint>
  <link name="motor_1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.055"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0.012" rpy="0 0 0"/><geometry><cylinder radius="0.012" length="0.02"/></geometry><material name="motor_grey"/></visual>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="body"/><child link="link_1"/><origin xyz="-0.05999999999999997 -0.10392304845413264 0" rpy="0 0 -2.0943951023931953"/>
    <axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1.0" velocity="10.0"/>
  </joint>
  <link name="link_1">
    <inertial><origin xyz="0.06 0 0" rpy="0 0 0"/><mass value="0.07"/><inertia ixx="1e-07" ixy="0" ixz="0" iyy="8.400000000000002e-05" iyz="0" izz="8.400000000000002e-05"/></inertial>
    <visual><origin xyz="0.06 0 0" rpy="0 0 0"/><geometry><box size="0.12 0.008 0.008"/></geometry><material name="link_orange"/></visual>
  </link>
  <joint name="wheel_1_joint" type="fixed">
    <parent link="link_1"/><child link="wheel_1"/><origin xyz="0.12 0 0" rpy="0 0 0"/>
  </joint>
  <link name="wheel_1">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.03"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="5.999999999999999e-06" iyz="0" izz="3.25e-06"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.02" length="0.01"/></geometry><material name="wheel_black"/></visual>
  </link>
  <joint name="motor_2_joint" type="fixed">
    <parent link="body"/><child link="motor_2"/><origin xyz="0.12 0 0" rpy="0 0 0"/>
  </joint>
  <link name="motor_2">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.055"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0.012" rpy="0 0 0"/><geometry><cylinder radius="0.012" length="0.02"/></geometry><material name="motor_grey"/></visual>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="body"/><child link="link_2"/><origin xyz="0.12 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1.0" velocity="10.0"/>
  </joint>
  <link name="link_2">
    <inertial><origin xyz="0.06 0 0" rpy="0 0 0"/><mass value="0.07"/><inertia ixx="1e-07" ixy="0" ixz="0" iyy="8.400000000000002e-05" iyz="0" izz="8.400000000000002e-05"/></inertial>
    <visual><origin xyz="0.06 0 0" rpy="0 0 0"/><geometry><box size="0.12 0.008 0.008"/></geometry><material name="link_orange"/></visual>
  </link>
  <joint name="wheel_2_joint" type="fixed">
    <parent link="link_2"/><child link="wheel_2"/><origin xyz="0.12 0 0" rpy="0 0 0"/>
  </joint>
  <link name="wheel_2">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.03"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="5.999999999999999e-06" iyz="0" izz="3.25e-06"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.02" length="0.01"/></geometry><material name="wheel_black"/></visual>
  </link>
  <joint name="motor_3_joint" type="fixed">
    <parent link="body"/><child link="motor_3"/><origin xyz="-0.05999999999999997 0.10392304845413264 0" rpy="0 0 2.0943951023931953"/>
  </joint>
  <link name="motor_3">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.055"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0.012" rpy="0 0 0"/><geometry><cylinder radius="0.012" length="0.02"/></geometry><material name="motor_grey"/></visual>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="body"/><child link="link_3"/><origin xyz="-0.05999999999999997 0.10392304845413264 0" rpy="0 0 2.0943951023931953"/>
    <axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1.0" velocity="10.0"/>
  </joint>
  <link name="link_3">
    <inertial><origin xyz="0.06 0 0" rpy="0 0 0"/><mass value="0.07"/><inertia ixx="1e-07" ixy="0" ixz="0" iyy="8.400000000000002e-05" iyz="0" izz="8.400000000000002e-05"/></inertial>
    <visual><origin xyz="0.06 0 0" rpy="0 0 0"/><geometry><box size="0.12 0.008 0.008"/></geometry><material name="link_orange"/></visual>
  </link>
  <joint name="wheel_3_joint" type="fixed">
    <parent link="link_3"/><child link="wheel_3"/><origin xyz="0.12 0 0" rpy="0 0 0"/>
  </joint>
  <link name="wheel_3">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.03"/><inertia ixx="3.25e-06" ixy="0" ixz="0" iyy="5.999999999999999e-06" iyz="0" izz="3.25e-06"/></inertial>
    <visual><origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.02" length="0.01"/></geometry><material name="wheel_black"/></visual>
  </link>
</robot>
