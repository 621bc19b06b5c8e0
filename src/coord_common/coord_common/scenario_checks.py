"""Checks of a parsed scenario that need the arm models (Pinocchio), so they
cannot live in coord_common.config, which arm_model imports.

`check_feasible` refuses, with a ConfigError naming the key:

- an arm base inside the object (any part's box) at its initial pose (or within
  BASE_CLEARANCE_M of it), or within BASE_CLEARANCE_M of another arm's base
  (`arms.<a>.base`);
- a start pose that inverse kinematics cannot reach from the arm's seed, the way
  the simulator and the arm modules compute it (`arms.<a>.grasp` or
  `arms.<a>.start_offset` when it lies beyond the arm's reach, `arms.<a>.seed[j]`
  for a seed outside joint j's limits, `arms.<a>.seed` otherwise);
- a squeeze larger than an arm of its pair can push along the line between the
  two grasps at its grasp posture, its own gravity torque taken off its torque
  limits, capacity (32) (`controller.squeeze[i].force`). This is necessary, not
  sufficient: the object's weight and `squeeze_margin` come on top.
"""

from __future__ import annotations

import numpy as np

from coord_common.arm_model import ArmModel
from coord_common.cell import initial_grasp_pose, initial_tool_pose
from coord_common.config import ConfigError, Scenario, load_scenario
from coord_common.distribution import capacity_alpha

BASE_CLEARANCE_M = 0.05


def _reach(model: ArmModel) -> tuple[np.ndarray, float]:
    """The first joint's origin in the world, and an upper bound on its distance
    to the tool frame: the link lengths (joint origin to joint origin) summed."""
    m = model.model
    tool = m.frames[model.tool_id]
    length = float(np.linalg.norm(tool.placement.translation))
    j = tool.parentJoint
    while m.parents[j] != 0:
        length += float(np.linalg.norm(m.jointPlacements[j].translation))
        j = m.parents[j]
    return np.array(m.jointPlacements[j].translation), length  # a root joint's origin does not move


def _check_bases(scenario: Scenario) -> None:
    obj = scenario.object
    X = obj.initial_pose.se3()
    boxes = [  # each part's box at the initial pose: its frame, centre and half extents with the clearance
        (X * obj.tree.placement(name), np.asarray(part.center), np.asarray(part.size) / 2.0 + BASE_CLEARANCE_M)
        for name, part in obj.tree.parts.items()
    ]
    seen: dict[str, np.ndarray] = {}
    for a, spec in scenario.arms.items():
        p = np.asarray(spec.base.position, dtype=float)
        if any(np.all(np.abs(Xp.actInv(p) - c) <= half) for Xp, c, half in boxes):
            raise ConfigError(
                f"arms.{a}.base",
                f"the base at {np.round(p, 3).tolist()} is inside the object at its initial pose "
                f"(or within {BASE_CLEARANCE_M} m of it)",
            )
        for b, q in seen.items():
            if np.linalg.norm(p - q) < BASE_CLEARANCE_M:
                raise ConfigError(f"arms.{a}.base", f"within {BASE_CLEARANCE_M} m of arm {b}'s base")
        seen[a] = p


def _model(scenario: Scenario, arm: str) -> ArmModel:
    spec = scenario.arms[arm]
    try:
        return ArmModel(spec, scenario.gravity)
    except (ValueError, RuntimeError) as exc:  # a URDF Pinocchio cannot read, no tool link, wrong torque_limits
        key, _, message = str(exc).partition(": ")
        if not message or " " in key:
            key, message = f"robots.{spec.robot.name}", str(exc)
        raise ConfigError(key, message) from None


def _start_posture(scenario: Scenario, arm: str, model: ArmModel) -> np.ndarray:
    spec = scenario.arms[arm]
    target = initial_tool_pose(scenario, arm)
    shoulder, reach = _reach(model)
    distance = float(np.linalg.norm(target.translation - shoulder))
    if not distance <= reach:  # no IK needed to refuse it (and none is tried on absurd numbers)
        key = "start_offset" if spec.start_offset is not None else "grasp"
        raise ConfigError(
            f"arms.{arm}.{key}",
            f"the start pose is {distance:.3f} m from the arm's first joint, beyond its reach of at most "
            f"{reach:.3f} m: move the base, the object or the grasp",
        )
    outside = (spec.seed < model.lower) | (spec.seed > model.upper)
    if np.any(outside):
        j = int(np.argmax(outside))
        raise ConfigError(
            f"arms.{arm}.seed[{j}]",
            f"{spec.seed[j]:.4g} rad is outside the joint's limits [{model.lower[j]:.4g}, {model.upper[j]:.4g}]",
        )
    try:
        return model.solve_ik(target, spec.seed)
    except ValueError as exc:
        why = str(exc).partition(": ")[2] or str(exc)
        raise ConfigError(
            f"arms.{arm}.seed", f"the start pose on grasp {spec.grasp!r}: {why}; try another seed"
        ) from None


def _push_capacity(model: ArmModel, q: np.ndarray, direction: np.ndarray) -> float:
    """The largest force the tool can push along `direction` at posture q with
    the arm holding itself up: capacity (32) in a frame whose x is `direction`."""
    model.update(q, np.zeros(model.n))
    u = direction / np.linalg.norm(direction)
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    v = np.cross(u, helper)
    v /= np.linalg.norm(v)
    R = np.column_stack([u, v, np.cross(u, v)])
    J = np.vstack([R.T @ model.J[:3], R.T @ model.J[3:]])
    return float(capacity_alpha(J, model.gravity_torque(q), model.torque_limits)[0])


def check_feasible(scenario: Scenario) -> None:
    """Raise ConfigError if the scenario cannot start as written (see the module docstring)."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # absurd but finite numbers: refused, not warned about
            _check(scenario)
    except ConfigError as exc:
        exc.in_file(None if scenario.path == "<memory>" else scenario.path)
        raise


def _check(scenario: Scenario) -> None:
    _check_bases(scenario)
    models, grasp_postures = {}, {}
    for a, spec in scenario.arms.items():
        models[a] = model = _model(scenario, a)
        q = _start_posture(scenario, a, model)
        if spec.grasped:
            grasp_postures[a] = q
        else:  # it squeezes once it has grasped: at its grasp posture, if that is reachable from the seed
            try:
                grasp_postures[a] = model.solve_ik(initial_grasp_pose(scenario, a), spec.seed)
            except ValueError:
                pass
    for i, s in enumerate(scenario.controller.squeeze):
        if s.between is None:  # a squeeze at a junction: (37)-(38) spread it over each side's arms
            continue
        a, b = s.between
        d = initial_grasp_pose(scenario, b).translation - initial_grasp_pose(scenario, a).translation
        for arm in (a, b):
            if arm not in grasp_postures:
                continue
            beta = _push_capacity(models[arm], grasp_postures[arm], d)
            if not abs(s.force) <= beta:
                raise ConfigError(
                    f"controller.squeeze[{i}].force",
                    f"{s.force:g} N is more than arm {arm} can push along the line between the grasps at its "
                    f"grasp posture: at most {beta:.4g} N with its own gravity torque taken off its limits",
                )


def load_checked_scenario(
    path: str, overrides: list[str] | None = None, default_robots_file: str | None = None
) -> Scenario:
    """`load_scenario`, then `check_feasible`."""
    scenario = load_scenario(path, overrides, default_robots_file)
    check_feasible(scenario)
    return scenario
