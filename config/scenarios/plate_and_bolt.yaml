# The memo's Figures 6-7 (section 3.3): two loosely fitted parts, a heavy bolt (4 kg)
# and a light plate (0.5 kg) seated against its head at a junction along x, the axis
# between the two grasps. Two KUKA iiwa 14 hold one part each and squeeze the
# junction with 5 N while they lift the pair 0.15 m, then carry it 0.15 m along x and
# back, each way in 0.5 s (3.5 m/s² at the peak), then set it down. In `constant` mode
# the junction feels the squeeze at rest only: accelerating towards the plate, the
# plate's arm carries more than the plate's share of the load and pulls it off the
# bolt (tension). Schema: docs/scenarios.md; junctions: docs/junctions.md.
name: plate_and_bolt
dt: 0.001
duration: 5.5
gravity: [0.0, 0.0, -9.81]

object:
  initial_pose: {position: [0.01, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]}   # the bolt's frame
  parts:
    bolt:                                    # the root part: its head's face is at x = 0.16
      mass: 4.0
      size: [0.36, 0.12, 0.12]
      center: [-0.02, 0.0, 0.0]
    plate:
      mass: 0.5
      size: [0.02, 0.18, 0.18]
      center: [0.01, 0.0, 0.0]
      joint:
        name: seat                           # the junction: the plate's frame on the head's face
        parent: bolt
        type: fixed
        origin: {position: [0.16, 0.0, 0.0]}
  grasps:                                    # in their part's frame; tool z points into the part
    bolt_end:   {part: bolt, position: [-0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    plate_face: {part: plate, position: [0.02, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}

arms:
  left:
    robot: iiwa14
    base: {position: [-0.85, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
    grasp: bolt_end
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]
  right:
    robot: iiwa14
    base: {position: [0.85, 0.0, 0.0], rpy: [0.0, 0.0, 3.141592653589793]}
    grasp: plate_face
    seed: [0.0, 0.6, 0.0, -1.4, 0.0, -1.0, 0.0]

trajectory:
  waypoints:                                 # the bolt's pose; minimum-jerk, rest-to-rest segments
    - {time: 0.0, position: [0.01, -0.15, 0.45]}
    - {time: 0.5, position: [0.01, -0.15, 0.45]}
    - {time: 1.5, position: [0.01, -0.15, 0.60]}
    - {time: 2.0, position: [0.01, -0.15, 0.60]}
    - {time: 2.5, position: [0.16, -0.15, 0.60]}   # towards the plate: tension in constant mode
    - {time: 3.0, position: [0.16, -0.15, 0.60]}
    - {time: 3.5, position: [0.01, -0.15, 0.60]}   # back: its braking pulls again
    - {time: 4.0, position: [0.01, -0.15, 0.60]}
    - {time: 5.0, position: [0.01, -0.15, 0.45]}

controller:
  kp: 400.0
  kv: 40.0
  squeeze:
    - {junction: seat, force: 5.0, axis: [1.0, 0.0, 0.0], mode: model}   # N, pressing the plate onto the head

sim:
  solver_iterations: 50
