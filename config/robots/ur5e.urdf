<?xml version="1.0"?>
<!--
  Universal Robots UR5e - self-contained, mesh-free URDF (kinematics + rigid-body dynamics).

  SOURCES (numbers re-typed by hand; no file copied):
   [1] Universal Robots, "DH Parameters for calculations of kinematics and dynamics",
       https://www.universal-robots.com/articles/ur/application-installation/dh-parameters-for-calculations-of-kinematics-and-dynamics/
       -> classic DH table (d1=0.1625, a2=-0.425, a3=-0.3922, d4=0.1333, d5=0.0997, d6=0.0996;
          alpha = pi/2, 0, 0, pi/2, -pi/2, 0), link masses 3.761, 8.058, 2.846, 1.37, 1.3, 0.365 kg,
          centres of mass in the classic DH frames:
          [0,-0.02561,0.00193] [0.2125,0,0.11336] [0.15,0,0.0265] [0,-0.0018,0.01634] [0,0.0018,0.01634] [0,0,-0.001159].
   [2] UniversalRobots/Universal_Robots_ROS2_Description, config/ur5e/physical_parameters.yaml
       -> inertia tensors about the CoM (expressed there in the DH-frame orientation, i.e. inertial rpy = (alpha_i,0,0)
          in ur_description link frames); base_mass 4.0 and base cylinder radius 0.06 / length 0.05;
          shoulder_offset 0.138 / elbow_offset 0.007 (used only to place the simple visual/collision cylinders).
   [3] UniversalRobots/Universal_Robots_ROS2_Description, config/ur5e/joint_limits.yaml
       -> position limits +-360 deg (elbow +-180 deg), velocity 180 deg/s = pi rad/s (all joints),
          effort 150,150,150,28,28,28 N*m.
   [4] ros-industrial ur_description config/ur5e/default_kinematics.yaml (nominal values)
       -> cross-check only: its joint origins are the same modified-DH transforms used below.

  FRAME CONVENTION: every link frame i is the *modified* (Craig) DH frame of joint i, obtained from UR's
  classic table by  origin(joint i) = Trans_x(a_{i-1}) Rot_x(alpha_{i-1}) Trans_z(d_i)  (a_0 = alpha_0 = 0),
  and every joint rotates about its local +z. Hence base_link = UR base frame (DH frame 0, same as the
  controller's "base" frame; NB: ur_description's "base_link" is this frame rotated by pi about z), and
  wrist_3_link = classic DH frame 6 = UR tool flange frame (a6 = 0, alpha6 = 0). FK equals UR's classic DH FK.
  tool0 is a massless fixed child of wrist_3_link with identity offset: +z points out of the flange
  (approach axis), origin on the flange face.

  DYNAMICS: CoM and inertia from [1]/[2] mapped from classic DH frame i to link frame i by
  p = Trans_x(a_i) Rot_x(alpha_i) p_DH and I = R I_DH R^T with R = Rot_x(alpha_i) (exact signed
  permutations); tensors are about the CoM, axes parallel to the link frame (inertial rpy = 0).
  Base link: 4.0 kg [2], solid-cylinder inertia r=0.06 m, h=0.05 m (approximation; irrelevant with fixed base).
  No joint damping/friction. Geometry: simple cylinders (approximate envelope, not the real shape).
-->
<robot name="ur5e">

  <material name="ur_grey"><color rgba="0.70 0.70 0.70 1.0"/></material>
  <material name="ur_blue"><color rgba="0.35 0.55 0.80 1.0"/></material>

  <!-- ===================== links ===================== -->
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="4.0"/>
      <!-- solid cylinder: ixx=iyy=m(3r^2+h^2)/12, izz=m r^2/2 -->
      <inertia ixx="0.00443333" ixy="0" ixz="0" iyy="0.00443333" iyz="0" izz="0.0072"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.05"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.05"/></geometry>
    </collision>
  </link>

  <link name="shoulder_link">
    <inertial>
      <origin xyz="0 -0.00193 -0.02561" rpy="0 0 0"/>
      <mass value="3.761"/>
      <inertia ixx="0.00700210" ixy="0.00001053" ixz="0.00000073" iyy="0.00657286" iyz="-0.00049994" izz="0.00648091"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.15"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.15"/></geometry>
    </collision>
  </link>

  <link name="upper_arm_link">
    <inertial>
      <origin xyz="-0.2125 0 0.11336" rpy="0 0 0"/>
      <mass value="8.058"/>
      <inertia ixx="0.01505885" ixy="-0.00005400" ixz="0.00000563" iyy="0.33388086" iyz="-0.00000181" izz="0.33247207"/>
    </inertial>
    <visual>
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.054" length="0.425"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.2125 0 0.138" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.054" length="0.425"/></geometry>
    </collision>
  </link>

  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.2422 0 0.0265" rpy="0 0 0"/>
      <mass value="2.846"/>
      <inertia ixx="0.00399632" ixy="-0.00001365" ixz="0.00137272" iyy="0.07879254" iyz="-0.00000660" izz="0.07848510"/>
    </inertial>
    <visual>
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.3922"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.1961 0 0.007" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="0.3922"/></geometry>
    </collision>
  </link>

  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0 -0.01634 -0.0018" rpy="0 0 0"/>
      <mass value="1.37"/>
      <inertia ixx="0.00165491" ixy="0.00000438" ixz="-0.00000282" iyy="0.00126279" iyz="-0.00010157" izz="0.00135962"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.09"/></geometry>
    </collision>
  </link>

  <link name="wrist_2_link">
    <inertial>
      <origin xyz="0 0.01634 -0.0018" rpy="0 0 0"/>
      <mass value="1.3"/>
      <inertia ixx="0.00135617" ixy="0.00000444" ixz="0.00000274" iyy="0.00096614" iyz="0.00005048" izz="0.00127827"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.09"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.09"/></geometry>
    </collision>
  </link>

  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0 0 -0.001159" rpy="0 0 0"/>
      <mass value="0.365"/>
      <inertia ixx="0.00018694" ixy="0.00000006" ixz="-0.00000017" iyy="0.00018908" iyz="-0.00000092" izz="0.00025756"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.02"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.02"/></geometry>
    </collision>
  </link>

  <!-- flange frame: +z out of the flange; explicit zero inertial so PyBullet does not default it to 1 kg -->
  <link name="tool0">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>

  <!-- ===================== joints (modified-DH placement) ===================== -->
  <!-- joint 1: Trans_z(d1) -->
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1625" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793"/>
  </joint>

  <!-- joint 2: Rot_x(alpha1 = pi/2), d2 = 0 -->
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150.0" velocity="3.141592653589793"/>
  </joint>

  <!-- joint 3: Trans_x(a2 = -0.425) -->
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150.0" velocity="3.141592653589793"/>
  </joint>

  <!-- joint 4: Trans_x(a3 = -0.3922) Trans_z(d4 = 0.1333) -->
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.3922 0 0.1333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793"/>
  </joint>

  <!-- joint 5: Rot_x(alpha4 = pi/2) Trans_z(d5 = 0.0997); translation written in parent axes -->
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.0997 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793"/>
  </joint>

  <!-- joint 6: Rot_x(alpha5 = -pi/2) Trans_z(d6 = 0.0996); translation written in parent axes -->
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.0996 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28.0" velocity="3.141592653589793"/>
  </joint>

  <!-- flange: Trans_x(a6 = 0) Rot_x(alpha6 = 0) = identity -->
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

</robot>
