# Robot registry: scenarios name an arm's `robot` from this file.
# urdf: a path relative to this file. Both the controllers and the simulator read it, so it
#   must not live in the simulator's data package; both shipped files are mesh-free.
# tool_link / tool_offset: the tool (grasp) frame, as an offset from that link's frame.
# torque_limits: the real actuators' limits (N*m), one per joint; the URDF's may be placeholders.
# joint_damping: viscous damping (N*m*s/rad) the simulator applies to every joint; the
#   controller models the same value.
iiwa14:
  urdf: iiwa14.urdf
  tool_link: lbr_iiwa_link_7
  tool_offset: {position: [0.0, 0.0, 0.045], rpy: [0.0, 0.0, 0.0]}
  torque_limits: [320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0]
  joint_damping: 0.0
  source: >-
    KUKA LBR iiwa 14 R820 data sheet (max. torques A1-A7); kinematics and inertias
    from pybullet_data/kuka_iiwa/model.urdf (lbr_iiwa.urdf.xacro, BSD), whose effort
    limits (300) are placeholders; iiwa14.urdf is that file with cylinders for meshes.
ur5e:
  urdf: ur5e.urdf
  tool_link: tool0
  tool_offset: {position: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
  torque_limits: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
  joint_damping: 0.0
  source: >-
    Universal Robots UR5e DH parameters, masses and centres of mass (UR's published
    DH page); inertias from Universal_Robots_ROS2_Description physical_parameters.yaml.
fr3:
  urdf: fr3.urdf
  tool_link: fr3_hand_tcp
  tool_offset: {position: [0.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
  torque_limits: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
  joint_damping: 0.0
  source: >-
    Franka Robotics FCI documentation: FR3 DH parameters and "Limits for Franka Research 3" (joint,
    velocity and torque limits); link inertials from frankarobotics/franka_description
    robots/fr3/inertials.yaml and the Franka Hand's from end_effectors/franka_hand/inertials.yaml;
    fr3.urdf is mesh-free, its header lists the sources. The tool frame is the hand's TCP.
