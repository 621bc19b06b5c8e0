"""Group membership (docs/modes.md), without middleware.

An arm that asks to join and grasps the object is taken in at the next stamp,
its share of the load ramped up from zero over `modes.transition_s` (its block
of P divided by a smooth s(t) from ~0 to 1); a leaving arm's share is ramped
down the same way and the arm is dropped once it carries nothing. A group
formed from no arm takes the object's load up (f and F_Ic times s(t)) from
whatever supported it before. An arm that stops grasping, or switches out
without a ramp, is dropped at once, and so is an arm that is lost (its arm
module gone: `lost`, until it asks to join again). Whether an arm may leave is
judged by a check the coordinator supplies (its capacities and the static load).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from coord_common.config import Scenario
from coord_common.modes import ARM_MODES, COOPERATIVE, IN_GROUP, INDEPENDENT, JOINING, LEAVING, LOST, OUT
from coord_common.trajectory import min_jerk

MIN_SHARE_SCALE = 1e-6  # s of an arm just taken in: its P block is divided by this

# (arm, remaining members) -> (may leave, why)
LeaveCheck = Callable[[str, list[str]], tuple[bool, str]]


class GroupMembership:
    def __init__(self, scenario: Scenario, leave_check: LeaveCheck):
        self.all_arms = scenario.arm_names
        self.transition_s = scenario.modes.transition_s
        self._leave_check = leave_check
        self.status = {a: (COOPERATIVE if scenario.arms[a].start_mode == COOPERATIVE else OUT) for a in self.all_arms}
        self.grasped = {a: scenario.arms[a].grasped for a in self.all_arms}
        self.ramp_from: dict[str, int] = {}  # stamp a join or leave ramp started
        self.group_from: int | None = None  # stamp a group formed from no arm (load take-up)
        self.notes = {a: "" for a in self.all_arms}
        self._requests: dict[str, str] = {}  # arm -> join | leave | drop, applied at the next stamp
        self.changes: list[tuple[int, str, str, str]] = []  # (stamp, arm, from, to)
        self.version = 0
        self.stamp = 0
        self.can_leave = {a: False for a in self.all_arms}
        self._leave_note = {a: "" for a in self.all_arms}  # the last leave check's reason
        self.members = [a for a in self.all_arms if self.status[a] in IN_GROUP]
        self.hold_note = ""  # why the path is held, when it is (the members' note)

    # ------------------------------------------------------------------ requests
    def leave_check_excludes(self, a: str) -> bool:
        """Is member `a` leaving, or asked to (its share is going)?"""
        return self.status[a] == LEAVING or self._requests.get(a) in ("leave", "drop")

    def leave_check(self, arm: str) -> tuple[bool, str]:
        """Whether the group can do without `arm`, and those already leaving."""
        rest = [a for a in self.members if a != arm and not self.leave_check_excludes(a)]
        return self._leave_check(arm, rest)

    def request(self, arm: str, cooperative: bool) -> tuple[bool, str]:
        """`<arm>/set_cooperative`, decided here, where the group is: (accepted, why).
        An accepted request is applied at the next stamp; a refused one changes nothing.
        The reply is the truth: what is accepted happens."""
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        st, pending = self.status[arm], self._requests.get(arm)
        if cooperative:
            if st in (JOINING, COOPERATIVE) or pending == "join":
                return True, f"{arm}: already {st if st in IN_GROUP else 'joining'}"
            if st == LEAVING or pending == "leave":
                return False, f"{arm}: refused: leaving the group is in progress"
            if not self.grasped[arm]:
                return False, f"{arm}: refused: not grasping the object (close the gripper with {arm}/grasp first)"
            self._requests[arm] = "join"
            return True, f"{arm}: joining the cooperative group"
        if st in (OUT, LOST) and pending != "join":
            return True, f"{arm}: already out of the group" + (" (lost)" if st == LOST else "")
        if st == LEAVING or pending == "leave":
            return True, f"{arm}: already leaving"
        if st == JOINING or pending == "join":
            return False, f"{arm}: refused: joining is in progress; leave once cooperative"
        ok, note = self.leave_check(arm)
        if not ok:
            return False, f"{arm}: refused: {note}"
        self._requests[arm] = "leave"
        return True, f"{arm}: leaving the cooperative group (its share ramps to zero): {note}"

    def on_mode(self, arm: str, mode: str) -> None:
        """An arm's own `<arm>/mode`: an arm that went independent by itself is out."""
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        if mode not in ARM_MODES:
            raise ValueError(f"unknown mode {mode!r}")
        if mode == INDEPENDENT and self.status[arm] in IN_GROUP and self._requests.get(arm) != "join":
            self._requests[arm] = "drop"

    def on_grasp_state(self, arm: str, grasped: bool) -> None:
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        self.grasped[arm] = bool(grasped)
        if not grasped and self.status[arm] in IN_GROUP:
            self._requests[arm] = "drop"

    def needed(self) -> list[str]:
        """Arms whose contact state the next stamp needs: the group and any joiner."""
        return [a for a in self.all_arms if self.status[a] in IN_GROUP or self._requests.get(a) == "join"]

    # ------------------------------------------------------------------ per stamp
    def _change(self, ns: int, a: str, to: str, note: str = "") -> None:
        self.changes.append((ns, a, self.status[a], to))
        self.status[a] = to
        self.notes[a] = note
        self.version += 1
        self.stamp = ns

    def apply_requests(self, ns: int) -> bool:
        """Apply the requests received since the last stamp, and end ramps that have
        run their course; returns whether the members changed."""
        before = tuple(self.members)
        was_empty = not before
        for a, req in list(self._requests.items()):
            if req == "join" and self.status[a] in (OUT, LOST):
                if not self.grasped[a]:
                    self.notes[a] = "refused: not grasping"
                    self.version += 1
                else:
                    self._change(ns, a, COOPERATIVE if was_empty else JOINING)
                    self.ramp_from[a] = ns
            elif req == "leave" and self.status[a] in (JOINING, COOPERATIVE):
                self._change(ns, a, LEAVING)
                self.ramp_from[a] = ns
            elif req == "drop" and self.status[a] in IN_GROUP:
                self._change(ns, a, OUT, "dropped: " + ("not grasping" if not self.grasped[a] else "switched out"))
        self._requests.clear()
        for a in self.all_arms:  # ramps that have run their course
            if self.status[a] in (JOINING, LEAVING) and (ns - self.ramp_from[a]) * 1e-9 >= self.transition_s:
                self._change(ns, a, COOPERATIVE if self.status[a] == JOINING else OUT)
        members = tuple(a for a in self.all_arms if self.status[a] in IN_GROUP)
        if members == before:
            return False
        if was_empty and members:
            self.group_from = ns
        self.members = list(members)
        return True

    def lose(self, arm: str, ns: int, why: str) -> bool:
        """The arm's module is gone: out of the group at once (no ramp: it commands
        nothing any more), its requests cancelled. Returns whether the members changed."""
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        self._requests.pop(arm, None)
        self.ramp_from.pop(arm, None)
        if self.status[arm] == LOST:
            return False
        was_member = self.status[arm] in IN_GROUP
        self._change(ns, arm, LOST, f"lost: {why}")
        self.can_leave[arm] = False
        if not was_member:
            return False
        self.members = [a for a in self.all_arms if self.status[a] in IN_GROUP]
        return True

    def hold(self, note: str, ns: int | None = None) -> None:
        """The path is held (the remaining members cannot carry on, or one stalls): said in
        their notes, from stamp ns when given."""
        self.hold_note = note
        if ns is not None:
            self.stamp = ns
        self.version += 1

    def share_scale(self, a: str, t_ns: int) -> float:
        """s of an arm ramping in (0 -> 1) or out (1 -> 0); 1 otherwise."""
        st = self.status[a]
        if st not in (JOINING, LEAVING):
            return 1.0
        s = min_jerk((t_ns - self.ramp_from[a]) * 1e-9 / self.transition_s)[0]
        return s if st == JOINING else 1.0 - s

    def ramped(self, ns: int) -> tuple[float, np.ndarray | None]:
        """Load take-up factor and the per-member share scales now (None: all 1)."""
        if self.group_from is None and not any(self.status[a] in (JOINING, LEAVING) for a in self.members):
            return 1.0, None  # the usual step: no ramp running
        lam = 1.0
        if self.group_from is not None:
            lam = min_jerk((ns - self.group_from) * 1e-9 / self.transition_s)[0]
            if lam >= 1.0:
                self.group_from = None
        scales = np.array([self.share_scale(a, ns) for a in self.members])
        return lam, (None if np.all(scales == 1.0) else np.maximum(scales, MIN_SHARE_SCALE))

    # ------------------------------------------------------------------ leaving
    def update_leave_checks(self) -> None:
        """Re-judge, for every member, whether it may leave now."""
        changed = False
        for a in self.all_arms:
            ok, note = self.leave_check(a) if self.status[a] in (JOINING, COOPERATIVE) else (False, "")
            changed |= ok != self.can_leave[a]
            self.can_leave[a], self._leave_note[a] = ok, note
        if changed:
            self.version += 1

    def group_status(self) -> dict[str, dict]:
        """Per arm: status, share scale, whether it may leave now, and a note."""
        ns = self.stamp
        held = self.hold_note
        return {
            a: {
                "status": self.status[a],
                "can_leave": self.can_leave[a],
                "note": (held if held and self.status[a] in IN_GROUP else "") or self.notes[a] or self._leave_note[a],
                "share_scale": self.share_scale(a, ns) if self.status[a] in IN_GROUP else 0.0,
            }
            for a in self.all_arms
        }
