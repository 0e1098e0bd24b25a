<?xml version="1.0"?>
<!--
  PUMA-type 3-DOF underwater manipulator of Filaretov & Konoplin (2015), section 4.

  Frames: right-forward-up like the vehicle's body frame X*Y*Z*. The root link
  arm_base is the arm's base at the mount point O, axes parallel to the body
  frame; where O lies in the body frame is a parameter of the software, not of
  this file.

  Zero pose: upper arm and forearm stretched forward along +Y, horizontal.
    joint_1 (waist)    axis +Z: positive turns counter-clockwise seen from above.
    joint_2 (shoulder) axis +X: q2 is the elevation of the upper arm above the
                        horizontal, positive up.
    joint_3 (elbow)    axis +X: q3 is the forearm's angle relative to the upper
                        arm, positive up.

  Links: cylinders of radius 0.05 m, neutrally buoyant, centre of mass at the
  link's centre; l1 = 0.05 m (along Z), l2 = l3 = 0.5 m (along Y at zero).
  Inertias about the centre of mass are the paper's diagonal values, the first
  one about the link's own axis (Z for link 1, Y for links 2 and 3).

  Position limits:
    joint_1 [-pi, pi]: one full turn of the waist, any heading, no wrap-around.
    joint_2 [-pi/2, pi]: from the upper arm hanging straight down, up through
      vertical to pointing straight back; covers the whole half-space in front
      of and above the base on the elbow-up branch (which needs q2 in
      [-pi/2, pi]) and the over-the-top (waist flipped) branch.
    joint_3 [-2.9, 2.9]: the forearm may fold back to 0.24 rad from the upper
      arm; there the axes are 0.12 m apart at the forearm's tip, more than the
      two radii (0.1 m). Targets closer than about 0.12 m to the shoulder are
      therefore out of reach.
  Velocity 3.0 rad/s and effort 60 N m for every joint.
-->
<robot name="puma3">

  <link name="arm_base"/>

  <joint name="joint_1" type="revolute">
    <parent link="arm_base"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" velocity="3.0" effort="60.0"/>
  </joint>

  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="3.3e-4" ixy="0" ixz="0" iyy="3.3e-4" iyz="0" izz="5e-4"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.05"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.05"/></geometry>
    </collision>
  </link>

  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5707963267948966" upper="3.141592653589793" velocity="3.0" effort="60.0"/>
  </joint>

  <link name="link_2">
    <inertial>
      <origin xyz="0 0.25 0" rpy="0 0 0"/>
      <mass value="3.9"/>
      <inertia ixx="8.4e-2" ixy="0" ixz="0" iyy="5e-3" iyz="0" izz="8.4e-2"/>
    </inertial>
    <visual>
      <origin xyz="0 0.25 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.5"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0.25 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.5"/></geometry>
    </collision>
  </link>

  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0.5 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.9" upper="2.9" velocity="3.0" effort="60.0"/>
  </joint>

  <link name="link_3">
    <inertial>
      <origin xyz="0 0.25 0" rpy="0 0 0"/>
      <mass value="3.9"/>
      <inertia ixx="8.4e-2" ixy="0" ixz="0" iyy="5e-3" iyz="0" izz="8.4e-2"/>
    </inertial>
    <visual>
      <origin xyz="0 0.25 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.5"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0.25 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.05" length="0.5"/></geometry>
    </collision>
  </link>

  <joint name="effector_joint" type="fixed">
    <parent link="link_3"/>
    <child link="effector"/>
    <origin xyz="0 0.5 0" rpy="0 0 0"/>
  </joint>

  <link name="effector"/>

</robot>
