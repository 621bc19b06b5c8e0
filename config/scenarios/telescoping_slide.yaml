# A parts-matching system (memo 2.1): a rod slides in a sleeve (a prismatic pair).
# Two KUKA iiwa 14 hold the two parts by their outer ends. They lift the pair
# 0.15 m, carry it 0.3 m sideways while extending it by 0.12 m, then set it down.
# x is the sleeve's pose plus the rod's extension. Schema: docs/scenarios.md;
# coordinates: docs/parts.md.
name: telescoping_slide
dt: 0.001
duration: 8.0
gravity: [0.0, 0.0, -9.81]

object:
  initial_pose: {position: [-0.075, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]}   # the sleeve's centre
  parts:
    sleeve:                                  # the root part
      mass: 2.0
      size: [0.3, 0.08, 0.08]
    rod:
      mass: 1.0
      size: [0.3, 0.05, 0.05]
      center: [0.05, 0.0, 0.0]
      joint:
        name: extension
        parent: sleeve
        type: prismatic
        origin: {position: [0.1, 0.0, 0.0]}  # at extension 0 the rod's outer end is 0.3 m from the sleeve's centre
        axis: [1.0, 0.0, 0.0]
        limits: [0.0, 0.15]
        initial: 0.0
  grasps:                                    # in their part's frame; tool z points into the part
    sleeve_end: {part: sleeve, position: [-0.15, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    rod_end:    {part: rod, position: [0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}

arms:
  left:
    robot: iiwa14
    base: {position: [-0.85, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    grasp: sleeve_end
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  right:
    robot: iiwa14
    base: {position: [0.95, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]}   # the rod's end comes 0.12 m closer
    grasp: rod_end
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]

trajectory:
  waypoints:                                 # the sleeve's pose, and the extension (m)
    - {time: 0.0, position: [-0.075, -0.15, 0.45], joints: {extension: 0.0}}
    - {time: 0.5, position: [-0.075, -0.15, 0.45]}
    - {time: 2.0, position: [-0.075, -0.15, 0.60]}
    - {time: 5.0, position: [-0.075, 0.15, 0.60], joints: {extension: 0.12}}
    - {time: 7.0, position: [-0.075, 0.15, 0.45]}

controller:
  kp: 400.0
  kv: 40.0
  joint_kp: 400.0    # 1/s^2, the extension's gain
  joint_kv: 40.0
  squeeze: []        # along the slide a squeeze is the joint's own force, not an internal one

sim:
  solver_iterations: 50
