"""PyBullet model of a multi-arm cell: the hardware stand-in (ROS-free).

Matched to the controller's Pinocchio models on purpose:
- link inertias from the URDF (URDF_USE_INERTIA_FROM_FILE), not from meshes;
- PyBullet's default link damping zeroed, URDF joint damping replaced by the
  robot registry's value (which the arm model includes);
- the default velocity motors disabled before torque control;
- torques clipped to the real actuators' limits (URDF limits are not enforced)
  and never applied when non-finite.
Grasps are JOINT_FIXED constraints between the tool frame and the grasp frame
on its part's link, whose frames PyBullet takes relative to each link's
centre-of-mass frame. A parts-matching object is one multibody: its root part
the base, each other part a link on a passive joint (docs/parts.md).
Collisions are off except between the object and the optional table.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as p

from coord_common.config import Scenario
from coord_common.se3 import all_finite, cross3, make_pose, matrix_to_quat_xyzw, quat_xyzw_to_matrix


def _pose(pos, orn) -> pin.SE3:
    return make_pose(np.asarray(pos), quat_xyzw_to_matrix(orn))


def load_arm_body(spec, client: int) -> tuple[int, list[int], dict[str, int]]:
    """Load an arm's URDF at its base pose, inertias from the file. Returns the
    body, its actuated joint indices, and each link name's index."""
    base = spec.base.se3()
    body = p.loadURDF(
        spec.robot.urdf,
        base.translation.tolist(),
        matrix_to_quat_xyzw(base.rotation).tolist(),
        useFixedBase=True,
        flags=p.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=client,
    )
    joints, link_of = [], {}
    for j in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, j, physicsClientId=client)
        link_of[info[12].decode()] = j
        if info[2] in (p.JOINT_REVOLUTE, p.JOINT_PRISMATIC):
            joints.append(j)
    return body, joints, link_of


class PyBulletCell:
    """k arms and one box-shaped object, stepped at the scenario's dt."""

    MAX_GRASP_FORCE = 1e5  # N: the constraint must not give way

    def __init__(self, scenario: Scenario, initial_q: dict[str, np.ndarray], gui: bool = False):
        self.scenario = scenario
        self.dt = scenario.dt
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        c = self.client
        p.setGravity(*scenario.gravity, physicsClientId=c)
        p.setTimeStep(self.dt, physicsClientId=c)
        p.setPhysicsEngineParameter(
            numSolverIterations=scenario.sim.solver_iterations, numSubSteps=scenario.sim.substeps, physicsClientId=c
        )
        self.arms: dict[str, dict] = {}
        for name, spec in scenario.arms.items():
            body, joints, link_of = load_arm_body(spec, c)
            for j in range(-1, p.getNumJoints(body, physicsClientId=c)):
                p.changeDynamics(
                    body,
                    j,
                    linearDamping=0.0,
                    angularDamping=0.0,
                    jointDamping=spec.robot.joint_damping,
                    physicsClientId=c,
                )
                p.setCollisionFilterGroupMask(body, j, 0, 0, physicsClientId=c)
            p.setJointMotorControlArray(body, joints, p.VELOCITY_CONTROL, forces=[0.0] * len(joints), physicsClientId=c)
            q0 = initial_q[name]
            if len(q0) != len(joints):
                raise ValueError(f"arms.{name}: {len(q0)} initial joint values for {len(joints)} joints")
            for j, qj in zip(joints, q0):
                p.resetJointState(body, j, float(qj), 0.0, physicsClientId=c)
            tool_link = link_of.get(spec.robot.tool_link)
            if tool_link is None:
                raise ValueError(f"arms.{name}: URDF has no link {spec.robot.tool_link!r}")
            self.arms[name] = {
                "body": body,
                "joints": joints,
                "tool_link": tool_link,
                "tool_offset": spec.robot.tool_offset.se3(),
                "limits": np.asarray(spec.robot.torque_limits),
                "constraint": None,
                "applied": np.zeros(len(joints)),
                "saturated_steps": 0,
                "torque_sq_sum": np.zeros(len(joints)),  # sum over steps of tau^2, per joint
                "torque_peak": np.zeros(len(joints)),  # max |tau| applied, per joint
                "names": [p.getJointInfo(body, j, physicsClientId=c)[1].decode() for j in joints],
            }
        self._make_object()
        self.table = None
        if scenario.table is not None:
            self._make_table()
        self.steps = 0
        self._joint_states: dict[str, tuple[int, np.ndarray, np.ndarray]] = {}  # arm -> (step, q, qd)
        self.nonfinite_commands = 0
        self.min_margin = 1.0  # min over steps, arms and joints of 1 - |tau|/tau_max applied

    # ------------------------------------------------------------------
    def _make_object(self) -> None:
        """The object as one multibody: the root part is the base, every other part a
        link on its joint (revolute, prismatic or fixed), in declaration order. Joints
        are passive: default motors off, no damping or friction unless the scenario asks."""
        c, o = self.client, self.scenario.object
        tree = o.tree
        colours = [[0.8, 0.5, 0.2, 1.0], [0.2, 0.5, 0.8, 1.0], [0.3, 0.7, 0.3, 1.0], [0.7, 0.3, 0.6, 1.0]]
        shapes, visuals, inertials, diagonals = [], [], [], []
        for i, part in enumerate(tree.parts.values()):
            half = (part.size / 2.0).tolist()
            centre = np.asarray(part.center, dtype=float).tolist()
            shapes.append(
                p.createCollisionShape(p.GEOM_BOX, halfExtents=half, collisionFramePosition=centre, physicsClientId=c)
            )
            visuals.append(
                p.createVisualShape(
                    p.GEOM_BOX,
                    halfExtents=half,
                    visualFramePosition=centre,
                    rgbaColor=colours[i % len(colours)],
                    physicsClientId=c,
                )
            )
            # PyBullet's inertial frame must be principal: diagonalize the inertia.
            evals, evecs = np.linalg.eigh(part.inertia)
            if np.linalg.det(evecs) < 0:
                evecs[:, 0] *= -1.0
            inertials.append(make_pose(part.com, evecs))  # CoM frame in the part frame
            diagonals.append(evals)
        self._obj_inertial = inertials[0]
        self._inertials = inertials  # each part's CoM frame in its part frame
        links = list(tree.parts.values())[1:]
        index = {name: i for i, name in enumerate(tree.parts)}  # PyBullet: -1 is the base, link i is part i + 1
        kinds = {"revolute": p.JOINT_REVOLUTE, "prismatic": p.JOINT_PRISMATIC, "fixed": p.JOINT_FIXED}
        for part in links:
            if part.joint.type not in kinds:
                raise ValueError(
                    f"object.parts.{part.name}.joint.type: PyBullet has no {part.joint.type} joint "
                    "(docs/parts.md: the helical case is checked in the ROS-free core)"
                )
        link_args = {}
        if links:
            link_args = dict(
                linkMasses=[part.mass for part in links],
                linkCollisionShapeIndices=shapes[1:],
                linkVisualShapeIndices=visuals[1:],
                linkPositions=[part.joint.origin.position.tolist() for part in links],
                linkOrientations=[matrix_to_quat_xyzw(part.joint.origin.se3().rotation).tolist() for part in links],
                linkInertialFramePositions=[X.translation.tolist() for X in inertials[1:]],
                linkInertialFrameOrientations=[matrix_to_quat_xyzw(X.rotation).tolist() for X in inertials[1:]],
                linkParentIndices=[index[part.joint.parent] for part in links],
                linkJointTypes=[kinds[part.joint.type] for part in links],
                linkJointAxis=[part.joint.unit_axis.tolist() for part in links],
            )
        X0 = o.initial_pose.se3()
        root = tree.parts[tree.root]
        self.object = p.createMultiBody(
            baseMass=root.mass,
            baseCollisionShapeIndex=shapes[0],
            baseVisualShapeIndex=visuals[0],
            basePosition=X0.translation.tolist(),
            baseOrientation=matrix_to_quat_xyzw(X0.rotation).tolist(),
            baseInertialFramePosition=root.com.tolist(),
            baseInertialFrameOrientation=matrix_to_quat_xyzw(inertials[0].rotation).tolist(),
            physicsClientId=c,
            **link_args,
        )
        self.part_link = {name: i - 1 for name, i in index.items()}
        self.object_joints = [self.part_link[tree.joint_part[j]] for j in tree.joint_names]  # moving ones, in x order
        for i in self.part_link.values():
            p.changeDynamics(self.object, i, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
            p.setCollisionFilterGroupMask(self.object, i, 0, 0, physicsClientId=c)
        # PyBullet 3.2.7 applies a localInertiaDiagonal given together with a damping to the base, whatever
        # the link (tests/test_junctions.py), so the inertias are set on their own. A link keeps PyBullet's
        # own, from its box in the inertial frame, where that is the scenario's to roundoff (a solid box):
        # the shipped runs stay bit for bit as they were.
        p.changeDynamics(self.object, -1, localInertiaDiagonal=diagonals[0].tolist(), physicsClientId=c)
        for i in self.part_link.values():
            have = np.array(p.getDynamicsInfo(self.object, i, physicsClientId=c)[2])
            if i >= 0 and not np.allclose(have, diagonals[i + 1], rtol=1e-12, atol=0.0):
                p.changeDynamics(self.object, i, localInertiaDiagonal=diagonals[i + 1].tolist(), physicsClientId=c)
        for link, j in zip(self.object_joints, tree.joints):
            dyn = {"jointDamping": j.damping}
            if j.limits is not None:
                dyn.update(jointLowerLimit=float(j.limits[0]), jointUpperLimit=float(j.limits[1]))
            p.changeDynamics(self.object, link, physicsClientId=c, **dyn)
            # The default velocity motor off; a Coulomb friction, if asked, as a motor holding zero speed.
            p.setJointMotorControl2(
                self.object, link, p.VELOCITY_CONTROL, targetVelocity=0.0, force=j.friction, physicsClientId=c
            )
            p.resetJointState(self.object, link, j.initial, 0.0, physicsClientId=c)
        # Every joint between parts is a junction with a force/torque sensor (it does not change the dynamics).
        self.junction_names = [part.joint.name for part in links]
        self._junction_links = [self.part_link[part.name] for part in links]
        for link in self._junction_links:
            p.enableJointForceTorqueSensor(self.object, link, True, physicsClientId=c)

    def _make_table(self) -> None:
        c, t = self.client, self.scenario.table
        half = (t.size / 2.0).tolist()
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.5, 0.5, 0.5, 1.0], physicsClientId=c)
        self.table = p.createMultiBody(0.0, shape, visual, t.position.tolist(), physicsClientId=c)
        # The object and the table collide with each other and nothing else.
        for i in self.part_link.values():
            p.setCollisionFilterGroupMask(self.object, i, 1, 1, physicsClientId=c)
        p.setCollisionFilterGroupMask(self.table, -1, 1, 1, physicsClientId=c)

    # ------------------------------------------------------------------ state
    def joint_state(self, arm: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, applied torque) in the arm's joint order. Read from PyBullet once per
        step (the bridge wants it to publish, then to actuate), copies handed out."""
        a = self.arms[arm]
        cached = self._joint_states.get(arm)
        if cached is None or cached[0] != self.steps:
            st = p.getJointStates(a["body"], a["joints"], physicsClientId=self.client)
            cached = (self.steps, np.array([s[0] for s in st]), np.array([s[1] for s in st]))
            self._joint_states[arm] = cached
        return cached[1].copy(), cached[2].copy(), a["applied"].copy()

    def object_state(self) -> tuple[pin.SE3, np.ndarray]:
        """Object frame pose and world-axes twist [v; w] of the object frame's origin."""
        c = self.client
        pos, orn = p.getBasePositionAndOrientation(self.object, physicsClientId=c)
        lin, ang = p.getBaseVelocity(self.object, physicsClientId=c)
        X_com = _pose(pos, orn)  # PyBullet reports the inertial (CoM) frame
        X = X_com * self._obj_inertial.inverse()
        w = np.asarray(ang)
        v = np.asarray(lin) + cross3(w, X.translation - X_com.translation)
        return X, np.concatenate([v, w])

    def object_joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity of each moving object joint, in x's order (empty for a rigid object)."""
        if not self.object_joints:
            return np.zeros(0), np.zeros(0)
        st = p.getJointStates(self.object, self.object_joints, physicsClientId=self.client)
        return np.array([s[0] for s in st]), np.array([s[1] for s in st])

    def part_pose(self, part: str) -> pin.SE3:
        """World pose of a part's frame (the root's is the object frame)."""
        link = self.part_link[part]
        if link < 0:
            return self.object_state()[0]
        ls = p.getLinkState(self.object, link, computeForwardKinematics=True, physicsClientId=self.client)
        return _pose(ls[4], ls[5])

    def part_poses(self) -> dict[str, pin.SE3]:
        return {part: self.part_pose(part) for part in self.part_link}

    def link_poses(self, arm: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """World pose (position, quaternion x y z w) of each URDF link frame of an arm,
        its fixed base link included (PyBullet's base pose is the base's CoM frame, so
        that one comes from the scenario), for /tf."""
        c, a = self.client, self.arms[arm]
        body = a["body"]
        if "link_names" not in a:  # once: link indices and names, the base link's
            n = p.getNumJoints(body, physicsClientId=c)
            a["link_names"] = [p.getJointInfo(body, j, physicsClientId=c)[12].decode() for j in range(n)]
            base = self.scenario.arms[arm].base.se3()
            a["base_link"] = (
                p.getBodyInfo(body, physicsClientId=c)[0].decode(),
                (base.translation.copy(), matrix_to_quat_xyzw(base.rotation)),
            )
        names = a["link_names"]
        states = p.getLinkStates(body, list(range(len(names))), computeForwardKinematics=True, physicsClientId=c)
        poses = dict([a["base_link"]])
        for name, ls in zip(names, states):
            poses[name] = (np.asarray(ls[4]), np.asarray(ls[5]))
        return poses

    def _grasp_link(self, arm: str) -> int:
        o = self.scenario.object
        return self.part_link[o.grasp_part(self.scenario.arms[arm].grasp)]

    def _link_com_pose(self, body: int, link: int) -> pin.SE3:
        """CoM frame of a link, its forward kinematics computed now."""
        if link < 0:
            pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.client)
        else:
            pos, orn = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=self.client)[:2]
        return _pose(pos, orn)

    def tool_pose(self, arm: str) -> pin.SE3:
        a = self.arms[arm]
        ls = p.getLinkState(a["body"], a["tool_link"], computeForwardKinematics=True, physicsClientId=self.client)
        return _pose(ls[4], ls[5]) * a["tool_offset"]

    def junction_wrenches(self) -> np.ndarray:
        """Each object joint's measured wrench (rows, in declaration order), as a force/torque
        sensor at the junction gives it: [f; m] the parent part applies to the child part, at
        the child part's (junction) frame origin, in its axes. PyBullet reports the reaction of
        the last step at the child link's CoM, in its inertial frame's axes."""
        out = np.zeros((len(self._junction_links), 6))
        if not self._junction_links:
            return out
        states = p.getJointStates(self.object, self._junction_links, physicsClientId=self.client)
        for r, (link, st) in enumerate(zip(self._junction_links, states)):
            w = st[2]
            out[r] = self._inertials[link + 1].act(pin.Force(np.array(w[:3]), np.array(w[3:]))).vector
        return out

    # ------------------------------------------------------------------ grasps
    def grasp_offset(self, arm: str) -> tuple[float, float]:
        """Distance (m) and angle (rad) from the arm's tool frame to its grasp frame."""
        o = self.scenario.object
        g = self.scenario.arms[arm].grasp
        X_grasp = self.part_pose(o.grasp_part(g)) * o.grasps[g].se3()
        d = X_grasp.inverse() * self.tool_pose(arm)
        return float(np.linalg.norm(d.translation)), float(np.linalg.norm(pin.log3(d.rotation)))

    def is_attached(self, arm: str) -> bool:
        return self.arms[arm]["constraint"] is not None

    def attach(self, arm: str) -> None:
        """Fix the arm's tool frame to the object at their current relative pose."""
        a = self.arms[arm]
        if a["constraint"] is not None:
            return
        X_tool = self.tool_pose(arm)
        link = self._grasp_link(arm)
        parent = self._link_com_pose(a["body"], a["tool_link"]).inverse() * X_tool
        child = self._link_com_pose(self.object, link).inverse() * X_tool
        cid = p.createConstraint(
            a["body"],
            a["tool_link"],
            self.object,
            link,
            p.JOINT_FIXED,
            [0, 0, 0],
            parent.translation.tolist(),
            child.translation.tolist(),
            matrix_to_quat_xyzw(parent.rotation).tolist(),
            matrix_to_quat_xyzw(child.rotation).tolist(),
            physicsClientId=self.client,
        )
        p.changeConstraint(cid, maxForce=self.MAX_GRASP_FORCE, physicsClientId=self.client)
        a["constraint"] = cid
        a["parent_R"] = parent.rotation.copy()  # the constraint's parent frame in the link's CoM frame (grasp_wrench)

    def grip(self, arm: str, close: bool) -> tuple[bool, str]:
        """The gripper: close (attach at the current relative pose) only within
        `modes.grasp_tolerance_m` (and 10 x that in rad) of the grasp frame; open
        (release). Returns (success, message)."""
        tol_m = self.scenario.modes.grasp_tolerance_m
        tol_rad = 10.0 * tol_m
        if not close:
            msg = f"{arm}: released" if self.is_attached(arm) else f"{arm}: already released"
            self.release(arm)
            return True, msg
        if self.is_attached(arm):
            return True, f"{arm}: already attached"
        dist, angle = self.grasp_offset(arm)
        if dist > tol_m or angle > tol_rad:
            return False, (
                f"{arm}: refused: tool frame {dist * 1e3:.1f} mm and {angle:.3f} rad from the grasp frame "
                f"(tolerance {tol_m * 1e3:g} mm, {tol_rad:g} rad)"
            )
        self.attach(arm)
        return True, f"{arm}: attached {dist * 1e6:.0f} um from the grasp frame"

    def release(self, arm: str) -> None:
        a = self.arms[arm]
        if a["constraint"] is not None:
            p.removeConstraint(a["constraint"], physicsClientId=self.client)
            a["constraint"] = None

    def grasp_wrench(self, arm: str) -> np.ndarray:
        """Wrench [f; m] the constraint applies to the object, at the grasp (tool)
        frame's origin, world axes. PyBullet reports the force on the parent (the
        arm) in world axes and the moment in the parent constraint frame's axes."""
        a = self.arms[arm]
        if a["constraint"] is None:
            return np.zeros(6)
        f0, f1, f2, m0, m1, m2 = p.getConstraintState(a["constraint"], physicsClientId=self.client)
        orn = p.getLinkState(a["body"], a["tool_link"], computeForwardKinematics=False, physicsClientId=self.client)[1]
        R_frame = quat_xyzw_to_matrix(orn) @ a["parent_R"]  # the last step's frames
        m = R_frame @ np.array([m0, m1, m2])
        return np.array([-f0, -f1, -f2, -m[0], -m[1], -m[2]])

    # ------------------------------------------------------------------ stepping
    def apply_torques(self, arm: str, tau: np.ndarray) -> bool:
        """Clip to the actuator limits and hold for the next step. A non-finite
        command is refused (zero torque, counted); returns whether it was clipped."""
        a = self.arms[arm]
        tau = np.asarray(tau, dtype=float)
        if tau.shape != a["applied"].shape or not all_finite(tau):
            self.nonfinite_commands += 1
            tau = np.zeros_like(a["applied"])
        limits = a["limits"]
        clipped = np.minimum(np.maximum(tau, -limits), limits)  # np.clip's numbers, without its wrapper
        saturated = bool((clipped != tau).any())
        a["saturated_steps"] += int(saturated)
        a["applied"] = clipped
        a["torque_sq_sum"] += clipped * clipped
        a["torque_peak"] = np.maximum(a["torque_peak"], np.abs(clipped))
        p.setJointMotorControlArray(
            a["body"], a["joints"], p.TORQUE_CONTROL, forces=clipped.tolist(), physicsClientId=self.client
        )
        return saturated

    def actuation_summary(self) -> dict:
        """The torques applied over the run, as the report gives them: saturated
        arm-steps, refused non-finite commands, the smallest margin to a limit, and
        per arm the RMS of the joint-torque norm (N*m) and the peak |tau_j| / tau_max,j."""
        n = max(1, self.steps)
        return {
            "saturated_steps": sum(d["saturated_steps"] for d in self.arms.values()),
            "nonfinite_commands": self.nonfinite_commands,
            "torque_limit_margin_min": self.min_margin,
            "joint_torque_rms_Nm": {a: float(np.sqrt(d["torque_sq_sum"].sum() / n)) for a, d in self.arms.items()},
            "joint_torque_peak_fraction": {
                a: float(np.max(d["torque_peak"] / d["limits"])) for a, d in self.arms.items()
            },
        }

    def torque_margin(self) -> float:
        """min over arms and joints of 1 - |tau|/tau_max for the torques applied now."""
        return min(float((1.0 - np.abs(a["applied"]) / a["limits"]).min()) for a in self.arms.values())

    def step(self) -> None:
        """Advance dt. Torque commands last one step: set them again before each."""
        p.stepSimulation(physicsClientId=self.client)
        self.steps += 1
        self.min_margin = min(self.min_margin, self.torque_margin())

    def close(self) -> None:
        if p.isConnected(self.client):
            p.disconnect(self.client)
