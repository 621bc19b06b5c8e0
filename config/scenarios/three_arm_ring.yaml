# Three iiwa 14 around a box, on three of its side faces: they lift it 0.15 m, carry it
# 0.2 m sideways and set it down, squeezing it along x. The scaling
# scenario of the benchmark (scripts/bench.sh). Schema: docs/scenarios.md.
name: three_arm_ring
dt: 0.001
duration: 6.0
gravity: [0.0, 0.0, -9.81]

object:
  mass: 6.0
  size: [0.4, 0.3, 0.2]
  initial_pose: {position: [0.0, 0.0, 0.45], rpy: [0.0, 0.0, 0.0]}
  grasps:
    left_face:  {position: [-0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    right_face: {position: [0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}
    front_face: {position: [0.0, -0.15, 0.0], rpy: [-1.5707963267948966, 0.0, 0.0]}

arms:
  left:
    robot: iiwa14
    base: {position: [-0.85, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    grasp: left_face
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  right:
    robot: iiwa14
    base: {position: [0.85, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]}
    grasp: right_face
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  front:
    robot: iiwa14
    base: {position: [0.0, -0.8, 0.0], rpy: [0.0, 0.0, 1.5707963267948966]}
    grasp: front_face
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]

trajectory:
  waypoints:
    - {time: 0.0, position: [0.0, 0.0, 0.45]}
    - {time: 0.5, position: [0.0, 0.0, 0.45]}
    - {time: 2.0, position: [0.0, 0.0, 0.6]}
    - {time: 4.0, position: [0.1, 0.1, 0.6]}
    - {time: 5.5, position: [0.1, 0.1, 0.45]}

controller:
  kp: 400.0
  kv: 40.0
  squeeze:
    - {between: [left, right], force: 20.0}
