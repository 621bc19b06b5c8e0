# Two Franka Research 3 (with Franka Hands) facing each other grasp a 2 kg box
# (an FR3 carries 3 kg), lift it 0.2 m, carry it 0.3 m sideways while turning it
# 30 deg about the vertical, and set it down, squeezing it with 20 N. The box is
# 0.8 m above the bases: a horizontal approach keeps joint 6 off its limit.
# On real FR3s behind franka_ros2: --set driver_profile=franka (docs/hardware.md).
# Schema: docs/scenarios.md.
name: two_arm_transport_fr3
dt: 0.001            # s, control and simulation step
duration: 8.0        # s of simulated time
gravity: [0.0, 0.0, -9.81]

object:
  mass: 2.0                      # kg (FR3 payload: 3 kg each)
  size: [0.4, 0.2, 0.2]          # m, box; inertia of a solid box unless `inertia` is given
  initial_pose: {position: [0.0, -0.15, 0.8], rpy: [0.0, 0.0, 0.0]}
  grasps:                        # grasp frames in the object frame; tool z points into the box
    left_face:  {position: [-0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    right_face: {position: [0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}

arms:
  left:
    robot: fr3
    base: {position: [-0.6, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    grasp: left_face
    seed: [0.0, 0.3, 0.0, -1.8, 0.0, 3.0, -2.356]
  right:
    robot: fr3
    base: {position: [0.6, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]}
    grasp: right_face
    seed: [0.0, 0.3, 0.0, -1.8, 0.0, 3.0, -2.356]

trajectory:
  waypoints:                     # world frame; minimum-jerk rest-to-rest segments
    - {time: 0.0, position: [0.0, -0.15, 0.8], rpy: [0.0, 0.0, 0.0]}
    - {time: 0.5, position: [0.0, -0.15, 0.8], rpy: [0.0, 0.0, 0.0]}
    - {time: 2.0, position: [0.0, -0.15, 1.0], rpy: [0.0, 0.0, 0.0]}
    - {time: 5.0, position: [0.0, 0.15, 1.0], rpy: [0.0, 0.0, -0.5235987755982988]}
    - {time: 7.0, position: [0.0, 0.15, 0.8], rpy: [0.0, 0.0, -0.5235987755982988]}

controller:
  kp: 400.0          # 1/s^2, object pose gain K_p (scalar or 6 values: x y z rx ry rz)
  kv: 40.0           # 1/s, K_v (critically damped with kp = 400)
  weights: {}        # per-arm 6x6 block of P (scalar, 6 diagonal values or 6x6); default identity
  squeeze:
    - {between: [left, right], force: 20.0}   # N, compression along the line between the grasps
  object_mass_scale: 1.0   # the controller's model of the object: mass and inertia times this
  posture_kp: 25.0         # null-space posture of 7-joint arms
  posture_kv: 10.0
  damping: 1.0e-6          # lambda of the damped inverse near singularities

sim:
  solver_iterations: 50
  gui: false
