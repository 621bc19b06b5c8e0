"""What the bridge does as a driver would, between the effort commands it receives
and the torques it applies (ROS-free).

Per arm it keeps the newest valid command and the step of the state that command
most likely answers (the newest state published before it arrived: a command cannot
answer a state not yet sent). At each step it applies that command, or, when there
is none yet or it is older than the watchdog bound, a safe hold (joint-space PD with
gravity compensation about where the hold began, as a brake would), counted and
reported once. The age of the command applied (steps between the state it answers
and the step it acts on) is counted per arm. A robot that compensates gravity itself
(`arms.<a>.hardware.gravity_compensated`) applies the command plus g(q) at the state
it acts on.

Its last line is the torque slew limit (`fault_response.torque_slew_Nm`): whatever it
applies, command or hold, moves each joint at most that far from the torque applied
at its previous cycle (clipped to the actuator limits, as the cell applies it). The
first torque of the run passes as it is; after that a switch (the hold beginning or
ending) ramps. The steps it cut are counted per arm (`slew_limited_steps`).

A real forward_command_controller has no such watchdog: it applies its last command
until another comes (docs/hardware.md says what to configure instead).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coord_common.arm_law import hold_torque
from coord_common.arm_model import ArmModel
from coord_common.config import Scenario
from coord_common.counts import percentile_of_counts
from coord_common.slew import SlewLimiter

# The hold: firm as a robot's stop on a dead controller (20 rad/s, critically damped; times M). Not
# stiffer: at 50 rad/s, an arm held so while it still grasped the box, against its partner under the
# object law, went into a growing oscillation in realtime (docs/hardware.md, "the watchdog").
HOLD_KP, HOLD_KV = 400.0, 40.0  # 1/s^2, 1/s
LATE_KEPT = 200  # the steps applied with a command more than one step old, kept for the report (when, how old)


@dataclass
class ArmDriver:
    model: ArmModel
    watchdog_steps: int
    command: np.ndarray | None = None
    answers_step: int = -1  # the step of the state the newest command answers
    hold_q: np.ndarray | None = None
    holding: bool = False
    ages: dict[int, int] = field(default_factory=dict)  # age in steps -> count
    held_steps: int = 0
    watchdog_trips: int = 0  # times the hold began after commands had come
    gravity_compensated: bool = False  # the robot adds g(q) to the command
    trips: list[tuple[int, int]] = field(default_factory=list)  # (step the hold began, step the last command answered)
    slew: SlewLimiter | None = None  # the last line: |tau_k - tau_k-1| <= torque_slew_Nm per joint
    late: list[tuple[int, int]] = field(default_factory=list)  # (step, age) of the first LATE_KEPT ages > 1

    def out(self, tau: np.ndarray) -> np.ndarray:
        return tau if self.slew is None else self.slew.limit(tau)[0]


class DriverStandIn:
    def __init__(self, scenario: Scenario, watchdog_steps: int):
        if watchdog_steps < 1:
            raise ValueError("watchdog_steps must be >= 1")
        self.arms = {
            a: ArmDriver(
                ArmModel(scenario.arms[a], scenario.gravity),
                watchdog_steps,
                gravity_compensated=scenario.arms[a].hardware.gravity_compensated,
            )
            for a in scenario.arm_names
        }
        for d in self.arms.values():
            d.slew = SlewLimiter(scenario.fault_response.torque_slew_Nm, d.model.torque_limits)

    def tripped(self, arm: str) -> bool:
        """Is the arm held by the watchdog (its commands stopped)? Lockstep does not wait for it."""
        d = self.arms[arm]
        return d.holding and d.command is not None
    def on_command(self, arm: str, tau: np.ndarray, newest_published_step: int) -> None:
        """A valid command (the node checks shape and finiteness)."""
        d = self.arms[arm]
        d.command = tau
        d.answers_step = newest_published_step

    def torque(self, arm: str, step: int, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, str]:
        """The torque for the step that begins at state `step`, and what it is:
        'command' ('command: ...' when a hold ends), or 'hold' (with why, the first time)."""
        d = self.arms[arm]
        age = step - d.answers_step
        if d.command is not None and age <= d.watchdog_steps:
            what = "command"
            if d.holding and d.watchdog_trips:
                what = f"command: commands again after {d.held_steps} held steps in all: hold released"
            d.holding = False
            d.ages[age] = d.ages.get(age, 0) + 1
            if age > 1 and len(d.late) < LATE_KEPT:
                d.late.append((step, age))
            if d.gravity_compensated:  # the robot's own gravity model, at the state the command acts on
                return d.out(d.command + d.model.gravity_torque(q)), what
            return d.out(d.command), what
        why = ""
        if not d.holding:
            d.holding = True
            d.hold_q = q.copy()
            if d.command is not None:
                d.watchdog_trips += 1
                d.trips.append((step, d.answers_step))
                why = f"no command for {age} steps (watchdog {d.watchdog_steps}): holding"
        d.held_steps += 1
        d.model.update(q, v)
        return d.out(hold_torque(d.model, d.hold_q, HOLD_KP, HOLD_KV)), "hold" + (f": {why}" if why else "")

    def summary(self, late_steps: bool = False) -> dict:
        """Per arm: command ages (p50, p99, max, fraction older than one step), holds;
        with `late_steps`, the first LATE_KEPT steps applied with a command more than one
        step old (for the run's summary, not the 1 Hz diagnostics)."""
        out = {}
        for a, d in self.arms.items():
            # From the counts per age: constant work each second however long the run.
            keys = sorted(d.ages)
            ages = np.array(keys, dtype=float)
            counts = np.array([d.ages[k] for k in keys], dtype=np.int64)
            n = int(counts.sum())
            out[a] = {
                "steps_commanded": n,
                "age_p50": percentile_of_counts(ages, counts, 50),
                "age_p99": percentile_of_counts(ages, counts, 99),
                "age_max": int(ages[-1]) if n else None,
                "older_than_one_step_fraction": float(counts[ages > 1].sum() / n) if n else None,
                "held_steps": d.held_steps,
                "watchdog_trips": d.watchdog_trips,
                "holds": [{"from_step": k, "last_command_answered_step": j} for k, j in d.trips],
                "slew_limited_steps": d.slew.limited_steps if d.slew is not None else 0,
            }
            if late_steps:
                out[a]["late_steps"] = [{"step": k, "age": j} for k, j in d.late]
        return out
