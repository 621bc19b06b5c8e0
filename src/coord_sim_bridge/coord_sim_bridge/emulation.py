"""The bridge behaving like a real driver (ROS-free): what its joint_states look like
and when they come, per arm, from the scenario's `arms.<a>.hardware` (preset by
`driver_profile`) and `sim.clock` (docs/hardware.md).

- **Names.** `joint_prefix` + the URDF's names, plus the profile's extra joints (a
  gripper, held at 0), in the profile's order (`ur`: alphabetical); the arrays are
  filled through one index prepared at start.
- **Stamps.** The driver's clock: k·dt from a base (`sim`: 0, `offset`: `offset_s`,
  `wall`: the wall clock at the start), plus the arm's `skew_s` and a seeded uniform
  jitter. It advances with the simulated robot, as a real driver's clock advances with
  the real one. /clock carries the base. The bridge records each state with the
  simulator's own time k·dt as log time, so that the evaluation can map stamps back.
- **Cycle.** In realtime timing the arm's state goes out, and its newest command is
  taken, every `rate_hz` period (a whole number of steps); the torque is held between.
- **Gravity.** A gravity-compensated robot applies command + g(q) (driver.py).
"""

from __future__ import annotations

import time

import numpy as np

from coord_common.config import Scenario
from coord_common.hardware import clock_origin_ns


def clock_base_ns(scenario: Scenario, wall_ns: int | None = None) -> int:
    """The stamp of step 0 (before any arm's skew)."""
    origin = clock_origin_ns(scenario)
    if origin is not None:
        return origin
    return time.time_ns() if wall_ns is None else wall_ns


class ArmEmulation:
    """One arm's driver as its subscribers see it."""

    def __init__(self, scenario: Scenario, arm: str, joint_names: list[str], base_ns: int):
        hw = scenario.arms[arm].hardware
        clock = scenario.sim.clock
        self.n = len(joint_names)
        names = [hw.joint_prefix + j for j in joint_names] + list(hw.ignore_joints)
        order = sorted(range(len(names)), key=names.__getitem__) if hw.sorted_state else list(range(len(names)))
        self.names = [names[i] for i in order]
        self.identity = order == list(range(self.n)) and len(names) == self.n
        self._order = np.array(order, dtype=np.intp)
        self._full = np.zeros(len(names))  # the arm's joints, then the extra ones (at rest)
        self.dt_ns = int(round(scenario.dt * 1e9))
        self.every = 1 if hw.rate_hz is None else int(round(1.0 / (hw.rate_hz * scenario.dt)))
        self.base_ns = base_ns + int(round(clock.skew_s.get(arm, 0.0) * 1e9))
        self.jitter_ns = int(round(clock.jitter_s * 1e9))
        self._rng = np.random.default_rng([clock.seed, scenario.arm_names.index(arm)])
        self.gravity_compensated = hw.gravity_compensated

    def stamp(self, k: int) -> int:
        """The stamp of this arm's state of step k (call once per state sent: the jitter is drawn here)."""
        ns = self.base_ns + k * self.dt_ns
        if self.jitter_ns:
            ns += int(self._rng.integers(-self.jitter_ns, self.jitter_ns, endpoint=True))
        return ns

    def arrays(self, q: np.ndarray, v: np.ndarray, effort: np.ndarray) -> tuple[np.ndarray, ...]:
        """position, velocity, effort in the published order."""
        if self.identity:
            return q, v, effort
        out = []
        for x in (q, v, effort):
            self._full[: self.n] = x
            out.append(self._full[self._order])
        return tuple(out)

    def due(self, k: int) -> bool:
        """Realtime: does this arm's driver cycle begin at step k?"""
        return k % self.every == 0
