# A parts-matching system held by three arms (memo 2.1, the rank condition: every
# part needs an arm): a heavy steel leaf (22 kg) hinged to a light one (1.5 kg). A KUKA
# iiwa 14 holds the heavy leaf by its outer edge and a UR5e by its front edge,
# squeezing it between them with 10 N; a second iiwa holds the light leaf. They
# lift it 0.12 m, fold the light leaf down 45 deg while turning the whole object
# 15 deg about the vertical, and set it down. The path needs all three: the leave
# check refuses every arm (the right iiwa is the light leaf's only arm; without
# either arm on the heavy leaf another would need more than 80 % of its capacity;
# docs/parts.md). Schema: docs/scenarios.md.
name: three_arm_hinge
dt: 0.001
duration: 7.5
gravity: [0.0, 0.0, -9.81]

object:
  initial_pose: {position: [0.02, 0.0, 0.45], rpy: [0.0, 0.0, 0.0]}   # the hinge line's centre
  parts:
    heavy_leaf:                              # the root part
      mass: 22.0
      size: [0.3, 0.35, 0.03]
      center: [-0.15, 0.0, 0.0]
    light_leaf:
      mass: 1.5
      size: [0.25, 0.35, 0.02]
      center: [0.125, 0.0, 0.0]
      joint:
        name: hinge
        parent: heavy_leaf
        type: revolute
        axis: [0.0, 1.0, 0.0]                # a positive angle folds the light leaf down
        limits: [-0.2, 1.8]
  grasps:                                    # in their part's frame; tool z points into the plate
    outer_edge: {part: heavy_leaf, position: [-0.3, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    front_edge: {part: heavy_leaf, position: [-0.15, -0.175, 0.0], rpy: [-1.5707963267948966, 0.0, 0.0]}
    light_edge: {part: light_leaf, position: [0.25, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}

arms:
  left:
    robot: iiwa14
    base: {position: [-0.9, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    grasp: outer_edge
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  front:
    robot: ur5e
    base: {position: [-0.13, -0.7, 0.0], rpy: [0.0, 0.0, -1.5707963267948966]}
    grasp: front_edge
    seed: [-0.3, 0.49, -1.92, -1.71, -1.27, 0.0]
  right:
    robot: iiwa14
    base: {position: [0.9, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]}
    grasp: light_edge
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]

trajectory:
  waypoints:                                 # the heavy leaf's pose, and the hinge angle (rad)
    - {time: 0.0, position: [0.02, 0.0, 0.45], joints: {hinge: 0.0}}
    - {time: 0.5, position: [0.02, 0.0, 0.45]}
    - {time: 2.0, position: [0.02, 0.0, 0.57]}
    - {time: 4.5, position: [0.02, 0.0, 0.57], rpy: [0.0, 0.0, 0.2617993877991494], joints: {hinge: 0.7853981633974483}}
    - {time: 6.5, position: [0.02, 0.0, 0.45], rpy: [0.0, 0.0, 0.2617993877991494]}

controller:
  kp: 400.0
  kv: 40.0
  joint_kp: 400.0
  joint_kv: 40.0
  squeeze:                                   # both on the heavy leaf: internal whatever the hinge does
    - {between: [left, front], force: 10.0}

sim:
  solver_iterations: 50
