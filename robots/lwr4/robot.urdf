<?xml version="1.0"?>
<!--
  lwr4: an LWR-like 7-DoF arm, written by hand from public facts; NOT KUKA's model.

  Kinematics (DESIGN.md 5; DH d1, d3, d5, d7 of the KUKA LWR 4+, as in the CentroEPiaggio/kuka-lwr
  and kuka-isir/rtt_lwr descriptions): joint axes A1 z, A2 -y, A3 z, A4 +y, A5 z, A6 -y, A7 z, all
  joint origins on the local z axis; base to A2 0.3105 m (A1 sits 0.1105 m above the base plate),
  A2 to A4 0.40 m, A4 to A6 0.39 m, A6 to flange 0.078 m. A7 is placed at the wrist point (A6):
  a z rotation on the z axis, so the flange pose is the same as with any other placement on that axis.
  Limits +-170 deg (A1, A3, A5, A7), +-120 deg (A2, A4, A6); velocity 110/110/128/128/204/184/184 deg/s;
  effort 176/176/100/100/100/38/38 N m.

  Masses: 4.0/4.0/3.0/2.7/1.7/1.8/0.3 kg for links 1-7 (the set attributed to Gaz, Flacco and
  De Luca 2014; 17.5 kg in total, close to the 16 kg KUKA quotes). No authoritative per-link inertia
  set is public, so every inertia below is that of the solid primitive drawn for the link, with its
  centre of mass at the primitive's centre:
    solid cylinder (axis z), mass m, radius r, length L:  Ixx = Iyy = m (3 r^2 + L^2) / 12,  Izz = m r^2 / 2
    solid sphere, radius r:                                Ixx = Iyy = Izz = 2 m r^2 / 5
    base    cylinder m 2.0 r 0.070 L 0.1105 -> 0.00448504, 0.0049   (fixed to the world; no effect)
    link_1  cylinder m 4.0 r 0.060 L 0.200  -> 0.0169333, 0.0072
    link_2  cylinder m 4.0 r 0.060 L 0.200  -> 0.0169333, 0.0072
    link_3  cylinder m 3.0 r 0.060 L 0.200  -> 0.0127, 0.0054
    link_4  cylinder m 2.7 r 0.060 L 0.200  -> 0.01143, 0.00486
    link_5  cylinder m 1.7 r 0.055 L 0.190  -> 0.00639979, 0.00257125
    link_6  sphere   m 1.8 r 0.060          -> 0.002592
    link_7  cylinder m 0.3 r 0.040 L 0.078  -> 0.0002721, 0.00024
  Shapes are primitives only (cylinder, sphere, box): no capsules, no meshes. Visual = collision.
  Base at the world origin, z up. Armature and joint damping live in robot.toml (both simulators
  read them from there).
-->
<robot name="lwr4">
  <material name="lwr_orange"><color rgba="1.0 0.45 0.0 1.0"/></material>
  <material name="lwr_grey"><color rgba="0.6 0.6 0.6 1.0"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05525" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00448504" ixy="0" ixz="0" iyy="0.00448504" iyz="0" izz="0.0049"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05525" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1105"/></geometry>
      <material name="lwr_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05525" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.1105"/></geometry>
    </collision>
  </link>

  <joint name="joint_a1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1105" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1.91986" effort="176"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0169333" ixy="0" ixz="0" iyy="0.0169333" iyz="0" izz="0.0072"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="joint_a2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.09440" upper="2.09440" velocity="1.91986" effort="176"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.0169333" ixy="0" ixz="0" iyy="0.0169333" iyz="0" izz="0.0072"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="joint_a3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="2.23402" effort="100"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.0127" ixy="0" ixz="0" iyy="0.0127" iyz="0" izz="0.0054"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="joint_a4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.09440" upper="2.09440" velocity="2.23402" effort="100"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.01143" ixy="0" ixz="0" iyy="0.01143" iyz="0" izz="0.00486"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="joint_a5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="3.56047" effort="100"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.00639979" ixy="0" ixz="0" iyy="0.00639979" iyz="0" izz="0.00257125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
    </collision>
  </link>

  <joint name="joint_a6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.09440" upper="2.09440" velocity="3.21141" effort="38"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.002592" ixy="0" ixz="0" iyy="0.002592" iyz="0" izz="0.002592"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="lwr_orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <joint name="joint_a7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="3.21141" effort="38"/>
  </joint>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0002721" ixy="0" ixz="0" iyy="0.0002721" iyz="0" izz="0.00024"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.078"/></geometry>
      <material name="lwr_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.039" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.078"/></geometry>
    </collision>
  </link>

  <!-- The flange (tool mounting face): 0.078 m past the wrist point, z out of the flange. -->
  <joint name="flange_joint" type="fixed">
    <parent link="link_7"/>
    <child link="flange"/>
    <origin xyz="0 0 0.078" rpy="0 0 0"/>
  </joint>
  <link name="flange"/>
</robot>
