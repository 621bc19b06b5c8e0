"""An arm's driver interface at run time (ROS-free): its joint names in and out, and
what its torque command means (`arms.<a>.hardware`, docs/hardware.md).

- **Names.** The driver's joint_states name the arm's joints `joint_prefix` + the
  URDF's names, in any order, plus joints that are not the arm's (`ignore_joints`:
  a gripper). `JointMap` turns a message's fields into (q, v) in the model's order
  with one index lookup, prepared once per layout (the decoder hands the same names
  list for every message of a layout). The command goes out in the model's order, as
  the effort controller's `joints` parameter lists them.
- **Gravity.** With `gravity_compensated` the robot adds g(q) itself, so the command
  is τ − g(q) (`to_driver`); a stand-in driver adds it back (`to_robot`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.config import HardwareSpec, Scenario
from coord_common.se3 import all_finite


class JointMap:
    """A driver's joint_states → (q, v) in `expected` order (the driver's names)."""

    def __init__(self, expected: list[str], ignore: tuple[str, ...] = (), what: str = "joint_states"):
        self.expected = list(expected)
        self.ignore = frozenset(ignore)
        self.what = what
        self._index = {name: i for i, name in enumerate(self.expected)}
        self._names: list[str] | None = None  # the layout prepared last
        self._take: np.ndarray | None = None  # positions in the message of each expected joint (None: as is)

    def _prepare(self, names) -> None:
        n = len(self.expected)
        take = np.full(n, -1, dtype=np.intp)
        for i, name in enumerate(names):
            j = self._index.get(name)
            if j is None:
                if name in self.ignore:
                    continue
                raise ValueError(f"{self.what}: unknown joint {name!r}")
            if take[j] >= 0:
                raise ValueError(f"{self.what}: expected joints {self.expected}, got {list(names)} ({name!r} twice)")
            take[j] = i
        if np.any(take < 0):
            missing = [self.expected[j] for j in np.flatnonzero(take < 0)]
            raise ValueError(f"{self.what}: expected joints {self.expected}, got {list(names)} (missing {missing})")
        self._take = None if len(names) == n and np.array_equal(take, np.arange(n)) else take
        self._names = list(names)

    def order(self, names, position, velocity) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) in the expected order; ValueError on wrong lengths, unknown or missing
        joints, or non-finite values of the arm's joints."""
        if len(position) != len(names) or len(velocity) != len(names):
            raise ValueError(f"{self.what}: {len(names)} names, {len(position)} positions, {len(velocity)} velocities")
        if names is not self._names and names != self._names:
            self._prepare(names)
        take = self._take
        if take is None:
            q, v = np.asarray(position, dtype=float), np.asarray(velocity, dtype=float)
        else:
            q, v = np.asarray(position, dtype=float)[take], np.asarray(velocity, dtype=float)[take]
        if not (all_finite(q) and all_finite(v)):
            raise ValueError(f"{self.what}: non-finite position or velocity")
        return q, v


class HardwareProfile:
    """One arm's driver: its names (`driver_names`, in the model's order), the map of
    its joint_states, and the torque it takes."""

    def __init__(self, spec: HardwareSpec, joint_names: list[str], model: pin.Model, arm: str = ""):
        self.spec = spec
        self.driver_names = [spec.joint_prefix + n for n in joint_names]
        clash = sorted(set(spec.ignore_joints) & set(self.driver_names))
        if clash:
            raise ValueError(f"arms.{arm}.hardware.ignore_joints: {clash} are the arm's own joints")
        self.joints = JointMap(self.driver_names, spec.ignore_joints)
        self.gravity_compensated = spec.gravity_compensated
        self._model = model
        self._data = model.createData()

    def state(self, names, position, velocity) -> tuple[np.ndarray, np.ndarray]:
        return self.joints.order(names, position, velocity)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q), as the robot's own model would compensate it."""
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, q))

    def to_driver(self, tau: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The command for the driver: τ, or τ − g(q) when the robot compensates gravity."""
        return tau - self.gravity(q) if self.gravity_compensated else tau

    def to_robot(self, command: np.ndarray, q: np.ndarray) -> np.ndarray:
        """What the robot applies for a command (a stand-in driver): command + g(q) when it compensates."""
        return command + self.gravity(q) if self.gravity_compensated else command


def clock_origin_ns(scenario: Scenario) -> int | None:
    """The stand-in driver's time of step 0 (/clock's start), when the scenario fixes
    it (`sim.clock.stamps` sim or offset); None for `wall` (the wall clock at start)."""
    c = scenario.sim.clock
    if c.stamps == "wall":
        return None
    return int(round(c.offset_s * 1e9)) if c.stamps == "offset" else 0
