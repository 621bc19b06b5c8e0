# Three arms of unequal capacity carry a heavy box: two KUKA iiwa 14 grasp its
# ends, a UR5e (28 N*m wrists, 150 N*m elsewhere) grasps its front face. The box
# is lifted 0.15 m, carried 0.15 m sideways and set down. Run it with
# `--set distribution.weights=capacity` (P from each arm's torque left, 32-33)
# and without (P = I, an even split). Schema: docs/scenarios.md.
name: three_arm_load_sharing
dt: 0.001
duration: 7.0
gravity: [0.0, 0.0, -9.81]

object:
  mass: 45.0
  size: [0.4, 0.3, 0.2]
  initial_pose: {position: [0.0, 0.0, 0.45], rpy: [0.0, 0.0, 0.0]}
  grasps:
    left_face:  {position: [-0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    right_face: {position: [0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}
    front_face: {position: [0.0, -0.15, 0.0], rpy: [-1.5707963267948966, 0.0, 0.0]}

arms:
  left:
    robot: iiwa14
    base: {position: [-0.9, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    grasp: left_face
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  right:
    robot: iiwa14
    base: {position: [0.9, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]}
    grasp: right_face
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  front:
    robot: ur5e
    base: {position: [0.0, -0.7, 0.0], rpy: [0.0, 0.0, -1.5707963267948966]}
    grasp: front_face
    seed: [-0.3, 0.49, -1.92, -1.71, -1.27, 0.0]

trajectory:
  waypoints:
    - {time: 0.0, position: [0.0, 0.0, 0.45], rpy: [0.0, 0.0, 0.0]}
    - {time: 0.5, position: [0.0, 0.0, 0.45], rpy: [0.0, 0.0, 0.0]}
    - {time: 2.5, position: [0.0, 0.0, 0.6], rpy: [0.0, 0.0, 0.0]}
    - {time: 4.5, position: [0.0, 0.15, 0.6], rpy: [0.0, 0.0, 0.0]}
    - {time: 6.5, position: [0.0, 0.15, 0.45], rpy: [0.0, 0.0, 0.0]}

controller:
  kp: 400.0
  kv: 40.0
  squeeze:
    - {between: [left, right], force: 20.0}

sim:
  solver_iterations: 50
