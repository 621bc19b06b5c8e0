# A parts-matching system (memo 2.1): two plates of 1.5 kg joined by a hinge along
# their common edge. Two KUKA iiwa 14 each hold one leaf by its outer edge. They
# lift it 0.15 m, fold the hinge from 0 to 60 deg while turning the whole object
# 20 deg about the vertical, then set it down, folded. x is the first leaf's pose
# plus the hinge angle. Schema: docs/scenarios.md; coordinates: docs/parts.md.
name: hinged_fold
dt: 0.001
duration: 8.0
gravity: [0.0, 0.0, -9.81]

object:
  initial_pose: {position: [0.0, -0.1, 0.45], rpy: [0.0, 0.0, 0.0]}   # the hinge line's centre
  parts:
    leaf_a:                                  # the root part: its frame is on the hinge line
      mass: 1.5
      size: [0.25, 0.3, 0.02]
      center: [-0.125, 0.0, 0.0]
    leaf_b:
      mass: 1.5
      size: [0.25, 0.3, 0.02]
      center: [0.125, 0.0, 0.0]
      joint:
        name: hinge
        parent: leaf_a
        type: revolute
        axis: [0.0, 1.0, 0.0]                # a positive angle folds leaf_b down
        limits: [-0.2, 1.8]
        initial: 0.0
  grasps:                                    # in their part's frame; tool z points into the plate
    left_edge:  {part: leaf_a, position: [-0.25, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    right_edge: {part: leaf_b, position: [0.25, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}

arms:
  left:
    robot: iiwa14
    base: {position: [-0.85, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    grasp: left_edge
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  right:
    robot: iiwa14
    base: {position: [0.85, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]}
    grasp: right_edge
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]

trajectory:
  waypoints:                                 # the root pose, and the hinge angle (rad)
    - {time: 0.0, position: [0.0, -0.1, 0.45], rpy: [0.0, 0.0, 0.0], joints: {hinge: 0.0}}
    - {time: 0.5, position: [0.0, -0.1, 0.45], rpy: [0.0, 0.0, 0.0]}
    - {time: 2.0, position: [0.0, -0.1, 0.60], rpy: [0.0, 0.0, 0.0]}
    - {time: 5.0, position: [0.0, -0.1, 0.60], rpy: [0.0, 0.0, 0.3490658503988659], joints: {hinge: 1.0471975511965976}}
    - {time: 7.0, position: [0.0, -0.1, 0.45], rpy: [0.0, 0.0, 0.3490658503988659]}

controller:
  kp: 400.0
  kv: 40.0
  joint_kp: 400.0    # 1/s^2, the hinge angle's gain
  joint_kv: 40.0
  squeeze: []

sim:
  solver_iterations: 50
