<?xml version="1.0"?>
<!--
  justin19: a Justin-like 19-DoF upper body (DLR Rollin' Justin), written by hand from public
  facts (DESIGN.md 5: DLR project pages; the public Justin19 kinematics in a-doering/rokin);
  NOT DLR's model.

  DoF: torso 3 (torso_joint_1 pan z, torso_joint_2 tilt +y, torso_joint_3 tilt +y: positive leans
  forward), two 7-DoF LWR-III-like arms (0.40 / 0.39 m segments, axes z -y z +y z -y z as the LWR),
  head 2 (pan, tilt) = 19 actuated joints. Justin's 4th torso joint is passive and coupled,
  q4 = -(q2 + q3), so the chest stays level (its orientation is Rz(q1)) for every q2, q3. A URDF
  <mimic> copies one joint, so the passive joint is two coincident joints about the same axis at
  the chest: torso_joint_4a mimics torso_joint_2 and torso_joint_4b mimics torso_joint_3, both with
  multiplier -1; they carry no coordinate of their own (yourdfpy, Pinocchio mimic=True, kinteach's
  MuJoCo build: joint equality constraints, no motors). Pinocchio 4.1 builds these mimic joints
  with nq = nv = 19 and gets forward kinematics, Jacobians, rnea, nle and gravity right, but its crba
  is wrong, computeCoriolisMatrix does not return and computeAllTerms/aba refuse them: use
  kinteach.robot.CoupledDynamics for M, C and all terms (see kinteach/robot/dynamics.py).
  Justin also bounds q2 + q3 to [0, 135] deg (the upper segment never leans back); not expressible
  as URDF limits, so not enforced here.

  Geometry: world origin on the mobile-base plate, z up, x forward. Torso base (pelvis) 0.59 m up;
  pan link 0.1 m, then two 0.3 m torso segments; shoulders 0.51 m apart and 0.19 m above the chest
  origin (1.48 m above the plate with the torso upright); arm bases rotated 30 deg in the chest frame
  (base z axis out of the shoulder, 30 deg below horizontal); hand TCP 0.12 m past the wrist point.
  Limits: torso +-120, +-90, [0, 135] deg; arms +-170, +-120, +-170, +-120, +-170, [-45, 80],
  [-45, 135] deg; head +-45, [-22.5, 45] deg. Arm velocity/effort limits as the LWR (lwr4);
  torso 60 deg/s, 300/500/400 N m; head 180 deg/s, 20 N m (plausible values, not DLR's).

  Masses (CAD values, DESIGN.md 5): torso 4.7 / 5.5 / 2.9 / 5.8 kg (pan link, lower and upper
  segment, chest = 0.5 kg passive-joint hub torso_link_4a + 5.3 kg chest box), arm links 2.6 / 2.3 / 2.2 / 2.2 / 1.1 / 1.6 / 0.7 kg, hand 2.0 kg, head 3.0 kg
  (+ 0.5 kg pan link). Inertias are those of the solid primitive drawn for each link, centre of mass
  at its centre: cylinder (axis z) Ixx = Iyy = m (3 r^2 + L^2) / 12, Izz = m r^2 / 2; sphere
  2 m r^2 / 5; box Ixx = m (y^2 + z^2) / 12 etc. Shapes: cylinder, sphere, box only (visual =
  collision). Armature and damping live in robot.toml.
-->
<robot name="justin19">
  <material name="grey"><color rgba="0.65 0.65 0.68 1.0"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.28 1.0"/></material>
  <material name="orange"><color rgba="1.0 0.45 0.0 1.0"/></material>

  <link name="base_link">  <!-- mobile-base pedestal, fixed to the world: its mass has no effect -->
    <inertial>
      <origin xyz="0 0 0.295" rpy="0 0 0"/>
      <mass value="40"/>
      <inertia ixx="1.38533" ixy="0" ixz="0" iyy="1.38533" iyz="0" izz="0.45"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.295" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="0.59"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.295" rpy="0 0 0"/>
      <geometry><cylinder radius="0.15" length="0.59"/></geometry>
    </collision>
  </link>

  <joint name="pelvis_joint" type="fixed">
    <parent link="base_link"/>
    <child link="pelvis"/>
    <origin xyz="0 0 0.59" rpy="0 0 0"/>
  </joint>

  <link name="pelvis">  <!-- torso base, 0.59 m above the mobile-base plate; massless frame -->
  </link>

  <joint name="torso_joint_1" type="revolute">
    <parent link="pelvis"/>
    <child link="torso_link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.0472" effort="300"/>
  </joint>

  <link name="torso_link_1">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4.7"/>
      <inertia ixx="0.0208367" ixy="0" ixz="0" iyy="0.0208367" iyz="0" izz="0.03384"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.1"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.1"/></geometry>
    </collision>
  </link>

  <joint name="torso_joint_2" type="revolute">
    <parent link="torso_link_1"/>
    <child link="torso_link_2"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5708" upper="1.5708" velocity="1.0472" effort="500"/>
  </joint>

  <link name="torso_link_2">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="5.5"/>
      <inertia ixx="0.055" ixy="0" ixz="0" iyy="0.055" iyz="0" izz="0.0275"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.1" length="0.3"/></geometry>
    </collision>
  </link>

  <joint name="torso_joint_3" type="revolute">
    <parent link="torso_link_2"/>
    <child link="torso_link_3"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="2.35619" velocity="1.0472" effort="400"/>
  </joint>

  <link name="torso_link_3">
    <inertial>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="2.9"/>
      <inertia ixx="0.0276225" ixy="0" ixz="0" iyy="0.0276225" iyz="0" izz="0.011745"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.3"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.3"/></geometry>
    </collision>
  </link>

  <!-- Justin's passive 4th torso joint, q4 = -(q2 + q3), as two coincident joints about the same
       axis (one URDF <mimic> copies one joint): torso_joint_4a = -q2, torso_joint_4b = -q3. -->
  <joint name="torso_joint_4a" type="revolute">
    <parent link="torso_link_3"/>
    <child link="torso_link_4a"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5708" upper="1.5708" velocity="1.0472" effort="500"/>
    <mimic joint="torso_joint_2" multiplier="-1" offset="0"/>
  </joint>

  <link name="torso_link_4a">  <!-- the passive joint's hub (0.5 kg of the chest's 5.8 kg CAD mass), a
       cylinder along y; its inertia about the axis keeps MuJoCo's coupling constraint stiff (a
       massless link between two coincident joints makes a near-zero-inertia mode that MuJoCo's
       constraint regularisation, proportional to the inverse inertia, turns soft) -->
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.00291667" ixy="0" ixz="0" iyy="0.00291667" iyz="0" izz="0.0025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.1" length="0.2"/></geometry>
      <material name="dark"/>
    </visual>
  </link>

  <joint name="torso_joint_4b" type="revolute">
    <parent link="torso_link_4a"/>
    <child link="chest"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.35619" upper="0" velocity="1.0472" effort="400"/>
    <mimic joint="torso_joint_3" multiplier="-1" offset="0"/>
  </joint>

  <link name="chest">  <!-- the 4th torso link of Justin, behind the passive joint: always level -->
    <inertial>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <mass value="5.3"/>
      <inertia ixx="0.0969900" ixy="0" ixz="0" iyy="0.0611266" iyz="0" izz="0.0786167"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><box size="0.22 0.36 0.3"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><box size="0.22 0.36 0.3"/></geometry>
    </collision>
  </link>

  <joint name="r_arm_mount" type="fixed">
    <parent link="chest"/>
    <child link="r_arm_base"/>
    <origin xyz="0 -0.255 0.19" rpy="2.0944 0 0"/>
  </joint>

  <link name="r_arm_base">  <!-- arm base: z out of the shoulder, 30 deg below horizontal -->
  </link>

  <joint name="r_arm_joint_1" type="revolute">
    <parent link="r_arm_base"/>
    <child link="r_arm_link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1.91986" effort="176"/>
  </joint>

  <link name="r_arm_link_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.6"/>
      <inertia ixx="0.005096" ixy="0" ixz="0" iyy="0.005096" iyz="0" izz="0.005096"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>

  <joint name="r_arm_joint_2" type="revolute">
    <parent link="r_arm_link_1"/>
    <child link="r_arm_link_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.91986" effort="176"/>
  </joint>

  <link name="r_arm_link_2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.00973667" ixy="0" ixz="0" iyy="0.00973667" iyz="0" izz="0.00414"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="r_arm_joint_3" type="revolute">
    <parent link="r_arm_link_2"/>
    <child link="r_arm_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="2.23402" effort="100"/>
  </joint>

  <link name="r_arm_link_3">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.00931333" ixy="0" ixz="0" iyy="0.00931333" iyz="0" izz="0.00396"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="r_arm_joint_4" type="revolute">
    <parent link="r_arm_link_3"/>
    <child link="r_arm_link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="2.23402" effort="100"/>
  </joint>

  <link name="r_arm_link_4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.00931333" ixy="0" ixz="0" iyy="0.00931333" iyz="0" izz="0.00396"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="r_arm_joint_5" type="revolute">
    <parent link="r_arm_link_4"/>
    <child link="r_arm_link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="3.56047" effort="100"/>
  </joint>

  <link name="r_arm_link_5">
    <inertial>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.00414104" ixy="0" ixz="0" iyy="0.00414104" iyz="0" izz="0.00166375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
    </collision>
  </link>

  <joint name="r_arm_joint_6" type="revolute">
    <parent link="r_arm_link_5"/>
    <child link="r_arm_link_6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.785398" upper="1.39626" velocity="3.21141" effort="38"/>
  </joint>

  <link name="r_arm_link_6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.002304" ixy="0" ixz="0" iyy="0.002304" iyz="0" izz="0.002304"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <joint name="r_arm_joint_7" type="revolute">
    <parent link="r_arm_link_6"/>
    <child link="r_arm_link_7"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="2.35619" velocity="3.21141" effort="38"/>
  </joint>

  <link name="r_arm_link_7">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.00049" ixy="0" ixz="0" iyy="0.00049" iyz="0" izz="0.00056"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
    </collision>
  </link>

  <joint name="r_hand_joint" type="fixed">
    <parent link="r_arm_link_7"/>
    <child link="r_hand"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>

  <link name="r_hand">  <!-- hand; link origin = TCP, 0.12 m past the wrist point -->
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00406667" ixy="0" ixz="0" iyy="0.00301667" iyz="0" izz="0.00375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.09 0.12 0.1"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.09 0.12 0.1"/></geometry>
    </collision>
  </link>

  <joint name="l_arm_mount" type="fixed">
    <parent link="chest"/>
    <child link="l_arm_base"/>
    <origin xyz="0 0.255 0.19" rpy="-2.0944 0 0"/>
  </joint>

  <link name="l_arm_base">  <!-- arm base: z out of the shoulder, 30 deg below horizontal -->
  </link>

  <joint name="l_arm_joint_1" type="revolute">
    <parent link="l_arm_base"/>
    <child link="l_arm_link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="1.91986" effort="176"/>
  </joint>

  <link name="l_arm_link_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.6"/>
      <inertia ixx="0.005096" ixy="0" ixz="0" iyy="0.005096" iyz="0" izz="0.005096"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>

  <joint name="l_arm_joint_2" type="revolute">
    <parent link="l_arm_link_1"/>
    <child link="l_arm_link_2"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="1.91986" effort="176"/>
  </joint>

  <link name="l_arm_link_2">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.00973667" ixy="0" ixz="0" iyy="0.00973667" iyz="0" izz="0.00414"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="l_arm_joint_3" type="revolute">
    <parent link="l_arm_link_2"/>
    <child link="l_arm_link_3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="2.23402" effort="100"/>
  </joint>

  <link name="l_arm_link_3">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.00931333" ixy="0" ixz="0" iyy="0.00931333" iyz="0" izz="0.00396"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="l_arm_joint_4" type="revolute">
    <parent link="l_arm_link_3"/>
    <child link="l_arm_link_4"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0944" upper="2.0944" velocity="2.23402" effort="100"/>
  </joint>

  <link name="l_arm_link_4">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.00931333" ixy="0" ixz="0" iyy="0.00931333" iyz="0" izz="0.00396"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>

  <joint name="l_arm_joint_5" type="revolute">
    <parent link="l_arm_link_4"/>
    <child link="l_arm_link_5"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96706" upper="2.96706" velocity="3.56047" effort="100"/>
  </joint>

  <link name="l_arm_link_5">
    <inertial>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.00414104" ixy="0" ixz="0" iyy="0.00414104" iyz="0" izz="0.00166375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.095" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.19"/></geometry>
    </collision>
  </link>

  <joint name="l_arm_joint_6" type="revolute">
    <parent link="l_arm_link_5"/>
    <child link="l_arm_link_6"/>
    <origin xyz="0 0 0.19" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.785398" upper="1.39626" velocity="3.21141" effort="38"/>
  </joint>

  <link name="l_arm_link_6">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.002304" ixy="0" ixz="0" iyy="0.002304" iyz="0" izz="0.002304"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <joint name="l_arm_joint_7" type="revolute">
    <parent link="l_arm_link_6"/>
    <child link="l_arm_link_7"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="2.35619" velocity="3.21141" effort="38"/>
  </joint>

  <link name="l_arm_link_7">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.7"/>
      <inertia ixx="0.00049" ixy="0" ixz="0" iyy="0.00049" iyz="0" izz="0.00056"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="orange"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
    </collision>
  </link>

  <joint name="l_hand_joint" type="fixed">
    <parent link="l_arm_link_7"/>
    <child link="l_hand"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/>
  </joint>

  <link name="l_hand">  <!-- hand; link origin = TCP, 0.12 m past the wrist point -->
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.00406667" ixy="0" ixz="0" iyy="0.00301667" iyz="0" izz="0.00375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.09 0.12 0.1"/></geometry>
      <material name="dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.05" rpy="0 0 0"/>
      <geometry><box size="0.09 0.12 0.1"/></geometry>
    </collision>
  </link>

  <joint name="head_joint_1" type="revolute">
    <parent link="chest"/>
    <child link="head_link_1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="0.785398" velocity="3.14159" effort="20"/>
  </joint>

  <link name="head_link_1">
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000466667" ixy="0" ixz="0" iyy="0.000466667" iyz="0" izz="0.0004"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.08"/></geometry>
    </collision>
  </link>

  <joint name="head_joint_2" type="revolute">
    <parent link="head_link_1"/>
    <child link="head_link_2"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.392699" upper="0.785398" velocity="3.14159" effort="20"/>
  </joint>

  <link name="head_link_2">
    <inertial>
      <origin xyz="0.02 0 0.1" rpy="0 0 0"/>
      <mass value="3"/>
      <inertia ixx="0.01452" ixy="0" ixz="0" iyy="0.01452" iyz="0" izz="0.01452"/>
    </inertial>
    <visual>
      <origin xyz="0.02 0 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.11"/></geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0.02 0 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.11"/></geometry>
    </collision>
  </link>
</robot>
