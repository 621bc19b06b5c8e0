# The transport (two_arm_transport.yaml) twice as fast: the same lift, carry with
# its 30 deg turn and set-down in half the time, at a driver's rate (UR: 500 Hz).
# The benchmark runs it at dt = 1 ms and 2 ms (scripts/bench.sh). Schema: docs/scenarios.md.
name: fast_transport
dt: 0.002            # s, control and simulation step
duration: 4.0        # s of simulated time
gravity: [0.0, 0.0, -9.81]

object:
  mass: 4.0                      # kg
  size: [0.4, 0.2, 0.2]          # m, box; inertia of a solid box unless `inertia` is given
  initial_pose: {position: [0.0, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]}
  grasps:                        # grasp frames in the object frame; tool z points into the box
    left_face:  {position: [-0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 0.0]}
    right_face: {position: [0.2, 0.0, 0.0], rpy: [0.0, 1.5707963267948966, 3.141592653589793]}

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

trajectory:
  waypoints:                     # world frame; minimum-jerk rest-to-rest segments
    - {time: 0.0, position: [0.0, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]}
    - {time: 0.25, position: [0.0, -0.15, 0.45], rpy: [0.0, 0.0, 0.0]}
    - {time: 1.0, position: [0.0, -0.15, 0.65], rpy: [0.0, 0.0, 0.0]}
    - {time: 2.5, position: [0.0, 0.15, 0.65], rpy: [0.0, 0.0, -0.5235987755982988]}
    - {time: 3.5, position: [0.0, 0.15, 0.45], rpy: [0.0, 0.0, -0.5235987755982988]}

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

coordinator:
  predict_delay_steps: 1   # lockstep: a command takes effect one step after its state
  sample_mid_step: true    # ... and acts, on average, half a step later still

sim:
  solver_iterations: 50
  substeps: 8              # integrate closer to the continuous arm (docs/timing.md)
  gui: false
