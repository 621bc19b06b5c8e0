"""The coordinator's per-step logic, without middleware.

It groups the arms' contact states into steps (sync.py: stamps within a
tolerance, as drivers are never in step); for each step that is due (every
`coordinator.period_steps`-th), it applies the group's pending changes
(group.py), estimates the object state (estimation.py) and computes psi_i and
F_s,i with the group's law, weights and load split (distributors.py). Each arm's
command carries that arm's own stamp of the step.

A stalled member (realtime: its newest stamp lagging another member's by more than
`stall_after_steps`, a few steps: late, not yet lost) no longer holds the steps up:
they are formed without it, its contact state predicted from its last one (a rigid
object's state from the other members' alone), and the path is brought to rest
over STALL_STOP_S, so that the others hold the object where it is and the one
that stalled, on its last command, is not dragged. If the others pass the leave
check's capacity test without it, its share of the load (and its squeezes) ramps to
them over the same time, as in a leave: its driver's brake does not carry it. Its
states in step again, the path and its share resume (over STALL_RESUME_S); lost, as below.

A lost arm (its module gone: its contact_state's liveliness lost, or its newest
stamp lagging the other members' by more than `lost_after_steps`) is dropped from
the group at once and no longer waited for. If the rest can carry the load (the
leave check's capacity test), they carry on along the path; if not, the path is
held where it is (coord_common.path_clock) and every remaining arm stays in
(docs/modes.md, "A lost arm").

A coordinator that starts mid-run (a restart) must not begin the path anew: with
`await_path_times`, it computes nothing until each needed arm has said (its
<arm>/path_time) whether it was idle or holds its grasp where a lost coordinator left
it; then it starts the path at the held path time, at rest, and resumes it over
RESUME_RAMP_S (docs/modes.md, "A coordinator restarted"). It never starts while an arm
says another coordinator commands it.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.config import Scenario
from coord_common.distribution import capacity_weights, weighted_pinv
from coord_common.input_checks import ContactStateBounds, StampGuard
from coord_common.modes import COOPERATIVE, LOST, PATH_COMMANDED, PATH_HELD, PATH_STATES
from coord_common.object_model import ObjectModel
from coord_common.path_clock import PathClock
from coord_common.stamps import StepClock, seconds
from coord_common.trajectory import min_jerk
from coord_coordinator.coordinator_law import (
    CoordinatorLaw,
    CoordinatorOutput,
    check_weights,
    coordinator_from_scenario,
    junction_margin,
)
from coord_coordinator.distributors import make_split
from coord_coordinator.estimation import OBJECT_SOURCE, ExternalOdometry, make_estimator
from coord_coordinator.group import MIN_SHARE_SCALE, GroupMembership
from coord_coordinator.sync import StepSync

CAPACITY_DELAY_STEPS = 2  # a capacity stamped s is used from the step stamped s + 2 dt (on_capacity)
HOLD_SEARCH_S = 1.0  # how far along the path a lost arm's hold looks for where the object is
LEAVE_CHECK_PERIOD_S = 0.05  # how finely the leave check samples the rest of the path
LEAVE_FLAGS_PERIOD_S = 0.5  # how often the group's published can_leave flags are refreshed
UNHEARD_AFTER_S = 1.0  # a member not heard of at all is lost after this much of the others' time
FIRST_STATES_GRACE_S = 0.1  # after a member's first state, this much of the others' time before its stamps count
# A member whose stamps lag is stalled or lost only once the others have sent this many states
# since its last (or as many as the bound has steps, if fewer). After a stall of every member at
# once (a DDS stall: one process SIGSTOPped once held up another's traffic too), the first one
# back is hundreds of steps ahead of the rest until their next state, a moment later: stamps
# alone dropped a healthy arm then.
MIN_OTHER_STATES = 10
STALL_STOP_S = 0.1  # a member stalled: the path's rate falls to 0 over this (PathClock.stop)
STALL_RESUME_S = 0.25  # ... and, no member stalling, rises to 1 again over this
STALL_SHED_FACTOR = 2  # lagging this many times stall_after_steps, a stalled member's share goes to the others
RESUME_RAMP_S = 1.0  # a held path resumes from rest, its rate rising to 1 over this (PathClock.resume)
JUNCTION_SOURCE = "/junction/"  # + the junction's name: a sensed junction wrench among a step's sources


class CoordinatorCore:
    def __init__(
        self,
        scenario: Scenario,
        state_source: str = "contact_odom",
        lost_after_steps: int = 0,
        await_path_times: bool = False,
        stall_after_steps: int = 0,
    ):
        self.scenario = scenario
        self.all_arms = scenario.arm_names
        tree = scenario.object.tree
        if state_source == "object_odom" and tree.joints:
            raise ValueError("state_source object_odom gives the root alone: an object with joints needs contact_odom")
        # The part each arm's grasp moves with (memo 2.1: every part needs an arm for G to have full rank).
        self.body_of_arm = {a: tree.body_of(scenario.object.grasp_part(scenario.arms[a].grasp)) for a in self.all_arms}
        self.bodies = tree.bodies
        self.leave_max = scenario.modes.leave_utilization_max
        self.leave_at_rest_s = scenario.modes.leave_at_rest_s
        self.estimator = make_estimator(state_source)
        self.state_source = state_source
        self.split = make_split(scenario)
        self.method = scenario.distribution.method
        dist = scenario.distribution
        self.weights_mode = dist.weights
        self.complement_q = dist.complement_q
        # Per-arm, per-direction structure and contact factors (section 3.2, iii-iv).
        self.factor = {a: np.diag(scenario.controller.weights[a]) for a in self.all_arms}
        self.alphas: dict[str, np.ndarray] = {}
        self._laws: dict[tuple[str, ...], CoordinatorLaw] = {}
        self._base_P_of: dict[tuple[str, ...], np.ndarray] = {}  # P of each group before ramps
        self._last_state: tuple[np.ndarray, np.ndarray] | None = None
        self._last_accel: tuple[tuple[str, ...], np.ndarray] | None = None  # (group, a) commanded last
        self._last_t = 0.0  # path time of the last step computed (the run's time while the path runs)
        self._last_run_t = 0.0  # the run's time of the last step computed
        self.path = PathClock()  # the path's own time: held when the remaining arms cannot carry on
        self._leave_flags_version, self._leave_flags_t = -1, 0.0
        self.last_estimate: tuple[int, np.ndarray, np.ndarray] | None = None  # (stamp, x, xd) of the last step
        self.clock = StepClock(scenario.dt)
        timing = scenario.coordinator
        self.period_steps = timing.period_steps
        self.predict_steps = timing.predict_delay_steps
        self.sample_mid_step = timing.sample_mid_step
        self.sync = StepSync(int(round(timing.sync_tolerance_steps * self.clock.dt_ns)))
        self.last_stamp: int | None = None  # the reference stamp of the last step formed
        self.step_stamps: dict[str, int] = {}  # each arm's stamp in the last step formed
        self.capacity_updates = 0  # times P was set from the arms' capacities (33)
        self._capacity_due: dict[str, tuple[int, np.ndarray]] = {}  # arm -> (stamp to use it from, alpha)
        self.weights_changed = False  # P changed at the last step formed (for the node to log)
        # Input checks (docs/safety.md): each arm's contact stamps and values.
        self.contact_stamps = {a: StampGuard(self.clock.dt_ns, scenario.input_checks) for a in self.all_arms}
        self.contact_bounds = {a: ContactStateBounds(scenario, a) for a in self.all_arms}
        self.rejected_contacts: dict[str, int] = {}  # implausible contact states, replaced by a prediction
        # Lost arms (docs/modes.md): liveliness per arm's contact_state (None: not heard of yet),
        # the arms reported gone and not yet dropped, and what was done, for the node to log.
        if lost_after_steps < 0:
            raise ValueError("lost_after_steps must be >= 0 (0: off)")
        self.lost_after_steps = lost_after_steps
        self._lost_after_ns = int(lost_after_steps * self.clock.dt_ns)
        if stall_after_steps < 0:
            raise ValueError("stall_after_steps must be >= 0 (0: off)")
        self.stall_after_steps = stall_after_steps
        self._stall_after_ns = int(stall_after_steps * self.clock.dt_ns)
        self.stalled: dict[str, int] = {}  # member -> its lag (ns) when last checked, while it lags
        self.stalls: list[dict] = []  # per stall: {arm, time, steps, to}: the run's times it began and ended
        self._stall_stopped = False  # the path was brought to rest for a stall (and is not held for a loss)
        self._stall_shares: dict[str, tuple[float, float, float, float]] = {}  # arm -> (t0, from, to, ramp_s)
        self.alive: dict[str, bool | None] = {a: None for a in self.all_arms}
        self._gone: dict[str, str] = {}  # arm -> why, acted on at the next contact state of any arm
        self._advanced_at: dict[str, int] = {}  # arm -> the others' newest stamp at its last state
        self._first_heard: dict[str, int] = {}  # arm -> the others' newest stamp at its first state
        self._states_taken = 0  # contact states taken, of every arm
        self._taken_at: dict[str, int] = {}  # arm -> _states_taken at its last state
        self.lost: dict[str, dict] = {}  # arm -> {time, why, outcome} of its last loss
        self.fault_log: list[str] = []  # lines for the node to log (and drain)
        self._held_for: tuple[str, bool] | None = None  # (lost arm, whether its release resumes the path)
        # A path held for a lost arm: (path time, run time) of the last step computed. The loss is
        # seen some steps later, the object having gone on meanwhile: the first step held looks for
        # the path time nearest the object from there on (_path_time_nearest).
        self._hold_from: tuple[float, float] | None = None
        self.input_rejections: list[tuple[str, str]] = []  # (topic, why), for the node to log and drain
        # A start mid-run (module docstring): each arm's (state, stamp, path time), and the decision.
        self.await_path_times = await_path_times
        self.path_times: dict[str, tuple[str, int, float]] = {}
        self.started = not await_path_times
        self._resume_from: float | None = None
        self.resumed: dict | None = None  # {time, path_time, arms}: the path taken over from held grasps
        self.notices: list[str] = []  # lines for the node to log at info level (and drain)
        # Squeezes at junctions in `measured` mode (memo 3.3, solution 1): each corrects its F_Ic by
        # integrating f_I minus the sensed squeeze along its axis, the junction's wrench a source of each step.
        self.measured = [
            (i, s) for i, s in enumerate(q for q in scenario.controller.squeeze if q.junction is not None)
            if s.mode == "measured"
        ]
        self.junction_sources = [JUNCTION_SOURCE + s.junction for _, s in self.measured]
        self.junction_correction = np.zeros(sum(1 for s in scenario.controller.squeeze if s.junction is not None))
        self._first_law_ns: int | None = None  # the first stamp a law was computed at
        # The margin mode's addition, computed once here: a law made for a group mid-run (the leave
        # check's) must not sample the whole path while the arms wait (their command would time out).
        self.junction_margin = None
        if any(s.junction is not None and s.mode == "margin" for s in scenario.controller.squeeze):
            self.junction_margin = junction_margin(scenario)
        self.group = GroupMembership(scenario, self._leave_check)
        self._select()
        # The load along the whole path (the object's, whichever arms carry it), once.
        self._path_loads = self._law_for(tuple(self.all_arms)).path_loads(LEAVE_CHECK_PERIOD_S)

    # ------------------------------------------------------------------ the group's law
    @property
    def members(self) -> list[str]:
        return list(self.group.members)

    @property
    def qp_fallbacks(self) -> int:
        return self.split.fallbacks

    def _law_for(self, members: tuple[str, ...]) -> CoordinatorLaw:
        if members not in self._laws:
            self._laws[members] = coordinator_from_scenario(self.scenario, list(members), self.junction_margin)
        return self._laws[members]

    def parts_without_arm(self, arms: list[str]) -> list[str]:
        """The parts that move on their own and that none of `arms` holds."""
        held = {self.body_of_arm[a] for a in arms}
        return [b for b in self.bodies if b not in held]

    def _select(self) -> None:
        """Make the group's current members' law the one in use (none while a part
        has no arm of the group: G has no full rank, memo 2.1)."""
        members = tuple(self.group.members)
        if not members or self.parts_without_arm(list(members)):
            self.law = None
            return
        self.law = self._law_for(members)
        self._base_P_of.setdefault(members, self.law.P.copy())

    # ------------------------------------------------------------------ leaving check
    def leave_check(self, arm: str) -> tuple[bool, str]:
        """Can the group carry the load without `arm`?"""
        return self.group.leave_check(arm)

    def _leave_check(self, arm: str, rest: list[str]) -> tuple[bool, str]:
        """The capacity check (_capacity_check), then: out but still attached, the arm
        holds its pose until released, so the path must be at rest meanwhile."""
        ok, note = self._capacity_check(arm, [a for a in rest if a not in self._stall_shares])
        if not ok:
            return ok, note
        # Out but still attached, the arm holds its pose until released: leave at rest.
        t = self._last_t
        times, _, moving = self._path_loads
        until = t + self.scenario.modes.transition_s + self.leave_at_rest_s
        if np.any(moving[(times >= t - LEAVE_CHECK_PERIOD_S) & (times <= until)]):
            return False, (
                f"the object moves on its path before t = {until:.2f} s (the ramp, modes.transition_s, "
                "and modes.leave_at_rest_s to release): out of the group but still attached, "
                f"{arm} would hold its pose against it"
            )
        return True, note

    def _capacity_check(self, arm: str, rest: list[str]) -> tuple[bool, str]:
        """The load of holding the object where it is, and of following the rest of the
        path (M_o a_d + N_o, sampled every LEAVE_CHECK_PERIOD_S), is split over the rest
        with their P; each arm's capacity use sum_d |F_d| / alpha_d (a bound on its joint
        torque use, 32) must stay under modes.leave_utilization_max all along."""
        if not rest:
            return False, "no arm would be left to carry the object"
        orphans = self.parts_without_arm(rest)
        if orphans:
            return False, (
                f"{arm} is the last arm on part {orphans[0]}: without it G loses rank and the part "
                "could not be controlled (memo 2.1)"
            )
        missing = [a for a in rest if a not in self.alphas]
        if missing:
            return False, f"no capacity report yet from {', '.join(missing)}"
        if self._last_state is None:
            return False, "no object state yet"
        law = self._law_for(tuple(rest))
        m: ObjectModel = law.model
        P = self._base_P_of.get(tuple(rest), law.P)
        q, v = self._last_state
        m.update(q, np.zeros_like(v))
        times, path, _ = self._path_loads
        ahead = times >= self._last_t - 1e-9
        # Columns: the static load where it is (gravity), then the rest of the path.
        loads = np.column_stack([m.nonlinear_effects(), path[ahead].T])
        F = weighted_pinv(m.grasp_map(), P) @ loads + law.internal_force_command()[0][:, None]
        alpha = np.concatenate([np.maximum(self.alphas[a], 1e-9) for a in rest])
        use_of = (np.abs(F) / alpha[:, None]).reshape(len(rest), 6, -1).sum(axis=1)  # arm x load
        i, j = np.unravel_index(int(np.argmax(use_of)), use_of.shape)
        who, use = rest[i], float(use_of[i, j])
        what = "to hold the object" if j == 0 else f"at t = {times[ahead][j - 1]:.2f} s of the path"
        if use > self.leave_max:
            if use >= 100.0:  # its torques at their limits: alpha ~ 0 gives an absurd percentage
                return False, (
                    f"without {arm}, {who} would need more than 100 times the torque capacity {what} "
                    f"(limit {self.leave_max:.0%}), as it reports almost none left (alpha {self.alphas[who].min():.2g})"
                )
            return False, (
                f"without {arm}, {who} would need {use:.0%} of its torque capacity {what} "
                f"(limit {self.leave_max:.0%})"
            )
        return True, f"without {arm}, the most loaded arm ({who}) would use {use:.0%} of its capacity"

    # ------------------------------------------------------------------ a start mid-run
    @property
    def path_time(self) -> float:
        """The path time x_d was sampled at in the last step (the run's time while the path runs)."""
        return self._last_t

    def on_path_time(self, arm: str, state: str, stamp: int, path_t: float) -> CoordinatorOutput | None:
        """An arm's <arm>/path_time; before the start, it may complete the start's decision."""
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        if state not in PATH_STATES:
            raise ValueError(f"path time state {state!r}")
        if not (np.isfinite(path_t) and path_t >= 0.0):
            raise ValueError(f"path time {path_t!r} is not a finite time >= 0")
        self.path_times[arm] = (state, stamp, float(path_t))
        return None if self.started else self._maybe_compute()

    def start_blocked(self) -> str:
        """Why the first step is not computed yet ('' once it may be)."""
        if self.started:
            return ""
        needed = [a for a in self.group.needed() if a in self.all_arms]
        if not needed:
            return "no arm in the group yet"
        missing = [a for a in needed if a not in self.path_times]
        if missing:
            return f"no path_time from {', '.join(missing)} yet"
        busy = [a for a in needed if self.path_times[a][0] == PATH_COMMANDED]
        if busy:
            return (
                f"{', '.join(busy)} {'says' if len(busy) == 1 else 'say'} another coordinator commands "
                "it (or one whose loss it has not noticed yet)"
            )
        return ""

    def _start(self) -> None:
        """Decide once: the path from its start, or from where the arms hold it."""
        self.started = True
        held = {a: v[2] for a, v in self.path_times.items() if v[0] == PATH_HELD and a in self.group.needed()}
        if held:
            self._resume_from = min(held.values())  # the arms' last commands: a step apart at most
            self.resumed = {"path_time": self._resume_from, "arms": sorted(held)}

    # ------------------------------------------------------------------ inputs
    def on_mode(self, arm: str, mode: str) -> None:
        self.group.on_mode(arm, mode)

    def request_cooperative(self, arm: str, cooperative: bool) -> tuple[bool, str]:
        """`<arm>/set_cooperative`: (accepted, why), applied at the next stamp (docs/modes.md).
        A lost arm may ask to join again once it is back (live, and its stamps fresh)."""
        if cooperative and arm in self.all_arms and self.group.status[arm] == LOST:
            why = self._not_back(arm)
            if why:
                return False, f"{arm}: refused: lost, and {why}"
        return self.group.request(arm, cooperative)

    # ------------------------------------------------------------------ lost arms
    def on_liveliness(self, arm: str, alive: bool) -> None:
        """Whether `<arm>/contact_state` has a live publisher (DDS liveliness). A loss is
        acted on at the next contact state of any arm (the run goes on: at the end of a
        run, when every node stops, nothing is changed)."""
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        was = self.alive[arm]
        self.alive[arm] = bool(alive)
        if alive:
            self._gone.pop(arm, None)
        elif was:
            self._gone[arm] = "its contact_state publisher lost liveliness (the arm module's process is gone)"

    def _not_back(self, arm: str) -> str:
        """Why a lost arm is not back yet ('' when it is)."""
        if self.alive[arm] is False:
            return "its contact_state publisher has not regained liveliness"
        members = [a for a in self.group.members if a != arm]
        if arm not in self.sync.newest:
            return "no contact state from it yet"
        if self._lost_after_ns and members:
            lag = self.sync.lag_ns([*members, arm]).get(arm, 0)
            if lag > self._lost_after_ns:
                return f"its newest contact state lags the group's by {lag / self.clock.dt_ns:.0f} steps"
        if self.sync.newest[arm] <= self.lost.get(arm, {}).get("stamp", -1):
            return "no contact state from it since it was lost"
        return ""

    def _liveliness_loss_due(self, arm: str, members: list[str]) -> bool:
        """A member's liveliness loss is acted on once its stamps lag another member's by two
        steps: a module stopped for a while (SIGSTOP) loses its liveliness too, and when it
        runs again its next state may come just after another arm's (lockstep: one step)."""
        others = [self.sync.newest[o] for o in members if o != arm and o in self.sync.newest]
        if arm not in members or not others or arm not in self.sync.newest:
            return True
        return max(others) - self.sync.newest[arm] >= 2 * self.clock.dt_ns

    def _check_lost(self) -> None:
        """Drop the arms reported gone, and the members whose stamps stopped."""
        members = self.group.members
        gone = {
            a: why
            for a, why in self._gone.items()
            if self.group.status[a] != LOST and self._liveliness_loss_due(a, members)
        }
        if self._lost_after_ns and len(members) >= 2:
            newest = self.sync.newest
            for a, lag in self.sync.lag_ns(members).items():
                # A coordinator started mid-run matches the arms' topics one after the other
                # while their states flow: an arm heard of later lags while it catches up, and
                # its first states may come with a gap (seen: 7 and 101 steps). It is lost only
                # once a step has been formed, if it has sent nothing while the others moved on
                # by the bound, and not within FIRST_STATES_GRACE_S of its first state; one not
                # heard of at all, after UNHEARD_AFTER_S.
                unheard = a not in newest
                bound = max(self._lost_after_ns, int(UNHEARD_AFTER_S * 1e9)) if unheard else self._lost_after_ns
                if not unheard and not self._silent_while_others_moved(a, members, bound):
                    continue
                if lag > bound and a not in gone and unheard:
                    gone[a] = f"no contact state from it in {lag * 1e-9:.3f} s of the other members' (UNHEARD_AFTER_S)"
                elif lag > bound and a not in gone:
                    gone[a] = (
                        f"its newest contact state lags the other members' by {lag / self.clock.dt_ns:.0f} steps "
                        f"(lost_after_steps {self.lost_after_steps})"
                    )
        for a, why in gone.items():
            self._lose(a, why)

    def _others_past_grace(self, a: str, members: list[str]) -> int | None:
        """The other members' newest stamp, once it is FIRST_STATES_GRACE_S past member `a`'s
        first state (heard of) and a step has been formed; None before."""
        newest = self.sync.newest
        if self.last_stamp is None:
            return None
        others = max((newest[o] for o in members if o != a and o in newest), default=newest[a])
        return others if others - self._first_heard.get(a, newest[a]) > FIRST_STATES_GRACE_S * 1e9 else None

    def _silent_while_others_moved(self, a: str, members: list[str], bound: int) -> bool:
        """Has member `a` (heard of) sent nothing while the others moved on by more than
        `bound` (ns), past the grace of its first states (_others_past_grace), and sent
        MIN_OTHER_STATES states meanwhile (or as many as the bound has steps)?"""
        others = self._others_past_grace(a, members)
        if others is None or others - self._advanced_at.get(a, self.sync.newest[a]) <= bound:
            return False
        return self._others_sent_since(a) >= min(MIN_OTHER_STATES, bound // self.clock.dt_ns)

    def _others_sent_since(self, a: str) -> int:
        """The contact states taken from the other arms since member `a`'s last (none of its own since)."""
        return self._states_taken - self._taken_at.get(a, 0)

    def _update_stalls(self) -> None:
        """Which members lag the others by more than `stall_after_steps` (heard of, past their
        first states' grace); the path stops at the first, and resumes once none lags."""
        members = self.group.members
        lags = self.sync.lag_ns(members) if len(members) >= 2 and self.last_stamp is not None else {}
        newest, dt_ns = self.sync.newest, self.clock.dt_ns
        now = {}
        for a, lag in lags.items():
            if a not in newest:
                continue
            if a in self.stalled:  # in step again only once it has caught up with the steps formed
                if newest[a] < self.last_stamp - self.sync.tolerance_ns:
                    now[a] = lag
                continue
            if (
                lag > self._stall_after_ns
                and self._others_past_grace(a, members) is not None
                and self._others_sent_since(a) >= min(MIN_OTHER_STATES, self.stall_after_steps)
            ):
                now[a] = lag
        t = self._last_run_t
        for a in set(self.stalled) - set(now):
            next(r for r in reversed(self.stalls) if r["arm"] == a)["to"] = t
            if a in self._stall_shares:  # its share back, over the path's resume
                self._stall_shares[a] = (t, self._stall_share(a, t), 1.0, STALL_RESUME_S)
        for a, lag in now.items():
            if a not in self.stalled:
                self.stalls.append({"arm": a, "time": t, "steps": round(lag / dt_ns), "to": None})
                self.fault_log.append(
                    f"{a} stalled at t = {t:.3f} s: its newest contact state lags the other members' by "
                    f"{lag / dt_ns:.0f} steps (stall_after_steps {self.stall_after_steps}); steps go on with its "
                    f"state predicted"
                    + (
                        ""
                        if self._held_for is not None or self.path.mode in ("hold", "stop")
                        else f", the path comes to rest over {STALL_STOP_S:g} s"
                    )
                )
            shedding = [m for m in self._stall_shares if m != a]  # shed, or its share not yet back
            record = next(r for r in reversed(self.stalls) if r["arm"] == a)
            if lag > STALL_SHED_FACTOR * self._stall_after_ns and not shedding and "shed" not in record:
                # Stalled this long, its driver has braked it (a brake carries no share): one
                # member at a time, so that a graph lagging here and there does not toss the load.
                ok, note = self._capacity_check(a, [m for m in self._carriers() if m != a and m not in now])
                record["shed"] = ok
                if ok:
                    self._stall_shares[a] = (t, self._stall_share(a, t), MIN_SHARE_SCALE, STALL_STOP_S)
                what = f"its share goes to the others over {STALL_STOP_S:g} s ({note})" if ok else ""
                self.fault_log.append(
                    f"{a} stalled {lag / dt_ns:.0f} steps at t = {t:.3f} s: {what or f'it keeps its share: {note}'}"
                )
        was = bool(self.stalled)
        self.stalled = now
        # Each time (a lost arm's return may have resumed the path while one still stalls).
        if now and self._held_for is None and self.path.mode not in ("hold", "stop"):
            self.path.stop(t, STALL_STOP_S)
            self._stall_stopped = True
            self.group.hold(
                f"holding: {', '.join(sorted(now))} stalled, the path comes to rest at t = {t:.3f} s", self.last_stamp
            )
        elif not now and was and self._stall_stopped:
            self._stall_stopped = False
            if self._held_for is None:  # (held for a lost arm: its return resumes the path)
                self.path.resume(t, STALL_RESUME_S)
                self.group.hold("", self.last_stamp)
                self.fault_log.append(
                    f"the path resumes at t = {t:.3f} s from t = {self.path.at(t)[0]:.3f} s of the path "
                    f"(at full rate {STALL_RESUME_S:g} s later): no member stalls"
                )

    def _carriers(self) -> list[str]:
        """The members that carry their share: not leaving (nor asked to), and not shed for a stall."""
        g = self.group
        return [a for a in g.members if not g.leave_check_excludes(a) and a not in self._stall_shares]

    def _stall_share(self, arm: str, t: float) -> float:
        """The scale of a stalled (or recovering) member's share of the load at run time t."""
        if arm not in self._stall_shares:
            return 1.0
        t0, s0, s1, T = self._stall_shares[arm]
        return s0 + (s1 - s0) * min_jerk((t - t0) / T)[0]

    def _stall_scales(self, members: list[str], t: float) -> np.ndarray | None:
        """Per member, the scale of its share while it stalls (None: all 1)."""
        for a in [a for a in self._stall_shares if a not in members]:
            del self._stall_shares[a]  # (lost, or out: the group's ramps are its)
        if not self._stall_shares:
            return None
        scales = np.array([self._stall_share(a, t) for a in members])
        for a, (t0, _, s1, T) in list(self._stall_shares.items()):
            if s1 == 1.0 and t >= t0 + T:
                del self._stall_shares[a]
        return None if np.all(scales == 1.0) else np.maximum(scales, MIN_SHARE_SCALE)

    def _lose(self, arm: str, why: str) -> None:
        """Drop `arm` from the group now; carry on without it if the rest can, else hold."""
        self._gone.pop(arm, None)
        ns = self.last_stamp if self.last_stamp is not None else self.sync.newest.get(arm, 0)
        changed = self.group.lose(arm, ns, why)
        self.sync.forget(arm)
        t = self._last_run_t
        record = {"time": t, "stamp": self.sync.newest.get(arm, -1), "why": why}
        self.lost[arm] = record
        if not changed:
            record["outcome"] = "it was not in the group"
            self.fault_log.append(f"{arm} lost at t = {t:.3f} s: {why}; it was not in the group")
            return
        self._select()
        rest = self.group.members
        if not rest:
            outcome = "no arm is left in the group: nothing is commanded"
        elif self.law is None:
            outcome = f"the remaining arms hold no arm on part {', '.join(self.parts_without_arm(rest))}: no command"
        else:
            ok, note = self._capacity_check(arm, rest)
            attached = self.group.grasped[arm] and self._path_moves_ahead()
            if ok and not attached and self._held_for is not None:  # held already, for another lost arm
                outcome = f"the path stays held for {self._held_for[0]}: {note}"
            elif ok and not attached:
                outcome = f"{', '.join(rest)} {'carries' if len(rest) == 1 else 'carry'} on along the path: {note}"
            else:
                if ok:  # the lost arm, still attached, is held by its driver: the path would drag it
                    note = (
                        f"{arm} still grasps the object and its driver holds it where it is: following the path "
                        f"would drag it; the path resumes when {arm}'s gripper opens ({note})"
                    )
                tau = self.path.hold(t) if self.path.mode != "hold" else self.path.at(t)[0]
                self._held_for = (arm, ok)
                self._hold_from = (tau, t)
                outcome = (
                    f"holding the object where it is (the path stopped at t = {tau:.3f} s), "
                    f"{', '.join(rest)} {'stays' if len(rest) == 1 else 'stay'} in the group: {note}"
                )
                self.group.hold(f"holding: the path stopped at t = {tau:.3f} s, {arm} lost: {note}")
        record["outcome"] = outcome
        self.fault_log.append(f"{arm} lost at t = {t:.3f} s: {why}; dropped from the group: {outcome}")

    def on_grasp_state(self, arm: str, grasped: bool) -> None:
        self.group.on_grasp_state(arm, grasped)

    def on_capacity(self, arm: str, alpha: np.ndarray, stamp: int | None = None) -> bool:
        """An arm's capacities alpha (32); once every arm has sent them, P of (33)
        becomes diag(1/alpha) (or q - alpha) times the configured factors.
        Returns whether P changed. Ignored when weights come from the config.
        Stamped (the arm's state it was computed at), it is used from that arm's step
        CAPACITY_DELAY_STEPS later, whenever it arrives before: in lockstep the same step
        every run, whatever order the topics arrive in (a message and a state of the
        same arm cross on different topics)."""
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        if alpha.shape != (6,) or not np.all(np.isfinite(alpha)) or np.any(alpha < 0.0):
            raise ValueError("capacity: 6 finite, non-negative values expected")
        if stamp is not None and arm in self.group.members:
            self._capacity_due[arm] = (stamp + CAPACITY_DELAY_STEPS * self.clock.dt_ns, alpha)
            return False
        return self._use_capacity(arm, alpha)

    def _use_due_capacities(self) -> bool:
        """Take in the stamped capacities due at this step; whether P changed."""
        changed = False
        for arm, (due, alpha) in list(self._capacity_due.items()):
            if arm not in self.group.members or self.step_stamps.get(arm, due) >= due:
                del self._capacity_due[arm]
                changed = self._use_capacity(arm, alpha) or changed
        return changed

    def _use_capacity(self, arm: str, alpha: np.ndarray) -> bool:
        self.alphas[arm] = alpha
        if len(self.alphas) < len(self.all_arms):
            return False
        members = self.group.members
        if self.weights_mode in ("config", "part_mass") or not members:
            return False
        form = "complement" if self.weights_mode == "capacity_complement" else "inverse"
        alphas = [np.maximum(self.alphas[a], 1e-6) for a in members]  # an exhausted direction: huge weight
        P = capacity_weights(alphas, form, self.complement_q) * np.concatenate([self.factor[a] for a in members])
        check_weights(P, 6 * len(members))
        self._base_P_of[tuple(members)] = P
        self.capacity_updates += 1
        return True

    @property
    def weights(self) -> np.ndarray | None:
        """P of the current group (before any share ramp)."""
        return self._base_P_of.get(tuple(self.group.members))

    def on_joint_state(self, arm: str, q: np.ndarray, v: np.ndarray) -> None:
        """Joint-space and torque-limited distributions only: refresh that arm's
        model (J, J^#, M, N; not timing-critical, memo 3.4)."""
        if self.split.arm_states is not None:
            self.split.arm_states.update(arm, q, v)

    def on_object_odom(self, ns: int, X: pin.SE3, twist: np.ndarray) -> CoordinatorOutput | None:
        if not isinstance(self.estimator, ExternalOdometry):
            raise ValueError("object odometry given, but the state comes from the contact states")
        self.sync.add(OBJECT_SOURCE, ns, (X, twist), needed=True)
        return self._maybe_compute()

    def on_junction_wrench(self, junction: str, ns: int, wrench: np.ndarray) -> CoordinatorOutput | None:
        """A junction's sensed wrench ([f; m] the parent applies to the child, junction frame), for a
        squeeze in `measured` mode; it is part of the step of its stamp."""
        source = JUNCTION_SOURCE + junction
        if source not in self.junction_sources:
            raise ValueError(f"no squeeze in measured mode at junction {junction!r}")
        wrench = np.asarray(wrench, dtype=float)
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise ValueError("junction wrench: 6 finite values expected")
        try:
            self.sync.add(source, ns, wrench, needed=bool(self.group.needed()))
        except ValueError as exc:
            raise ValueError(f"{junction}: junction wrench {exc}") from None
        return self._maybe_compute()

    def on_contact(self, arm: str, ns: int, X: pin.SE3, twist: np.ndarray) -> CoordinatorOutput | None:
        """An arm's contact state; returns psi and F_s once a step is complete (and due)."""
        if arm not in self.all_arms:
            raise ValueError(f"unknown arm {arm!r}")
        # A state from it: it lives (a module stopped for a while, SIGSTOP, lost its liveliness
        # and sends again; the regained event may come after this state).
        self._gone.pop(arm, None)
        why = self.contact_stamps[arm].check(ns)
        if why is not None:
            raise ValueError(f"{arm}: contact state {why}")
        needed = self.group.needed()
        bounds = self.contact_bounds[arm]
        why = bounds.check(ns, X, twist)
        if why is not None:
            # Not used: the step is formed with this arm's state predicted from its
            # last plausible one, so that the others' states of the step still count.
            predicted = bounds.predicted(ns)
            self.rejected_contacts[arm] = self.rejected_contacts.get(arm, 0) + 1
            self.input_rejections.append((f"{arm}/contact_state", why))
            if predicted is None:
                return None
            X, twist = predicted
        try:
            self.sync.add(arm, ns, (X, twist), needed=arm in needed)
        except ValueError as exc:
            raise ValueError(f"{arm}: contact state {exc}") from None
        # Where the others' stamps stood when this arm last sent (the stale-stamp check).
        self._advanced_at[arm] = max((v for o, v in self.sync.newest.items() if o != arm), default=ns)
        self._first_heard.setdefault(arm, self._advanced_at[arm])
        self._states_taken += 1
        self._taken_at[arm] = self._states_taken
        if self._gone or self._lost_after_ns:
            self._check_lost()
        if self._stall_after_ns:
            self._update_stalls()
        return self._maybe_compute()

    def _hold_over_gap(self, t_prev: float, t: float) -> bool:
        """No step was formed from t_prev to t, longer than a stall (realtime): every member was
        silent (a DDS stall held them all up, or the coordinator itself) while x_d ran on. The
        path is held as for a lost arm, where the object is along it (the bridge's watchdog
        brakes the arms meanwhile; a driver without one leaves them on their last torque), and
        resumes from rest, so the step after the gap does not chase x_d a gap ahead. Returns
        whether to resume it once this step has placed the hold."""
        gap_s = max(self._stall_after_ns, self.period_steps * self.clock.dt_ns) * 1e-9
        if not self._stall_after_ns or t - t_prev <= gap_s + 1e-12:
            return False
        if self._resume_from is not None or self._held_for is not None or self.path.mode in ("hold", "stop"):
            return False  # starting mid-run, or held already: their own resume applies
        tau = self.path.hold(t_prev)
        self._hold_from = (tau, t_prev)
        self.fault_log.append(
            f"no step from t = {t_prev:.3f} s to t = {t:.3f} s (every member silent): the path is held where the "
            f"object is and resumes from rest, at full rate {STALL_RESUME_S:g} s later"
        )
        return True

    def _path_moves_ahead(self) -> bool:
        """Does the path move anywhere after the path time of the last step?"""
        times, _, moving = self._path_loads
        return bool(np.any(moving[times >= self._last_t - LEAVE_CHECK_PERIOD_S]))

    def _maybe_resume(self, t: float) -> None:
        """A path held for a lost arm resumes (from rest, over RESUME_RAMP_S) once that arm
        has joined again and is cooperative, or, when the rest could carry on without it,
        once its gripper has let go."""
        arm, on_release = self._held_for
        if self.group.status[arm] == COOPERATIVE:
            why = f"{arm} is back in the group"
        elif on_release and not self.group.grasped[arm]:
            ok, note = self._capacity_check(arm, self.group.members)
            if not ok:
                return
            why = f"{arm} let go of the object ({note})"
        else:
            return
        self._held_for = None
        self._hold_from = None  # (resumed before a step was held: nothing to move)
        self.path.resume(t, RESUME_RAMP_S)
        self.group.hold("")
        self.fault_log.append(
            f"the path resumes at t = {t:.3f} s from t = {self.path.at(t)[0]:.3f} s of the path "
            f"(at full rate {RESUME_RAMP_S:g} s later): {why}"
        )

    # ------------------------------------------------------------------ a step
    def _sources(self) -> list[str]:
        needed = [a for a in self.group.needed() if a not in self.stalled]
        return needed + list(self.estimator.sources) + self.junction_sources if needed else []

    def _maybe_compute(self) -> CoordinatorOutput | None:
        if not self.started:
            if self.start_blocked():
                return None  # the states wait in the step grouping
            self._start()
        out = None
        while (step := self.sync.next_step(self._sources())) is not None:
            out = self._compute(step) or out
        return out

    def _compute(self, step: dict) -> CoordinatorOutput | None:
        fresh = next(a for a in self.all_arms if a in step)  # the step's stamp: this arm's
        ns = step[fresh][0]
        # The time base: the first arm's stamps, a stalled one's too (stamps compare across arms).
        ref = next(a for a in self.all_arms if a in step or a in self.stalled)
        self.step_stamps = {a: v[0] for a, v in step.items() if a in self.all_arms}  # (a stalled arm: none)
        for a in self.stalled:  # not in the step: its last state carried on, for a while
            predicted = self.contact_bounds[a].predicted(ns, STALL_SHED_FACTOR * self._stall_after_ns)
            if predicted is None:  # (none of its states was plausible: nothing to carry on)
                return None
            step[a] = (ns, predicted)
        k = self.clock.steps_between(self.sync.origin[ref], ns)
        self.last_stamp = ns
        self.weights_changed = bool(self._capacity_due) and self._use_due_capacities()
        if round(k) % self.period_steps:
            return None  # multi-rate: not this step; the arms keep the newest command
        if self.group.apply_requests(ns):
            self._select()
        members = self.group.members
        if not members or self.law is None:  # no group, or one that does not hold every part
            return None
        contacts = {a: v[1] for a, v in step.items()}
        q, v = self.estimator.estimate(contacts, members, self.law.model, predicted=self.stalled)
        self._last_state = (q, v)
        self.last_estimate = (ns, q, v)
        lam, scales = self.group.ramped(ns)
        stall = self._stall_scales(members, seconds(ns - self.sync.origin[ref])) if self._stall_shares else None
        if stall is not None:  # a stalled member's share goes to the others, as in a leave
            scales = stall if scales is None else np.minimum(scales, stall)
        P = self._base_P_of[tuple(members)]
        if scales is not None:  # each arm's block of P over its s (P stays symmetric)
            s6 = np.repeat(scales, 6)
            P = P / s6 if P.ndim == 1 else P / np.sqrt(np.outer(s6, s6))
            check_weights(P, 6 * len(members))
        # Trajectory time: from the start of the run, in the reference arm's stamps
        # (only differences of stamps are used: they may start anywhere).
        t = seconds(ns - self.sync.origin[ref])
        resume_after_gap = self._hold_over_gap(self._last_run_t, t)
        self._last_run_t = self._last_t = t
        rate = None
        if self._resume_from is not None:  # started mid-run: the path stands where the arms hold it
            tau, self._resume_from = self._resume_from, None
            self.path.start_at(t, tau)
            self.resumed["time"] = t
            if self._held_for is None:  # (held for a lost arm: that arm's return resumes it)
                self.path.resume(t, RESUME_RAMP_S)
            self.notices.append(
                f"started mid-run: the path stands at t = {tau:.3f} s of the path, where "
                f"{', '.join(self.resumed['arms'])} hold the grasp; "
                + ("it resumes from rest" if self._held_for is None else f"held for {self._held_for[0]}")
                + f", at full rate {RESUME_RAMP_S:g} s later"
            )
        if self._held_for is not None:
            self._maybe_resume(t)
        running = self.path.running
        if not running:  # the path's own time (held, or resuming): x_d = X(tau)
            self._last_t = self.path.at(t)[0]
        if self._hold_from is not None:  # the first step held: from this step's state
            tau_from, t_from = self._hold_from
            tau = self._path_time_nearest(tau_from, min(HOLD_SEARCH_S, t - t_from), q[:3])
            self._hold_from = None
            self.path.move_hold(tau)
            self._last_t = tau
            self.fault_log.append(
                f"at t = {t:.3f} s: the path is held at t = {tau:.3f} s, the nearest point of it to the object"
            )
        if resume_after_gap:
            self.path.resume(t, STALL_RESUME_S)
        if self.predict_steps or self.sample_mid_step:
            q, v, t = self._compensate(q, v, t, members)
        if not running:
            t, r, rdot = self.path.at(t)
            rate = (r, rdot)
        self.correct_junctions(ns, step)
        distribute = self.split.distributor(members, self.law)
        out = self.law.compute(
            t,
            q,
            v,
            P,
            distribute,
            load_scale=lam,
            pair_scales=scales,
            junction_offsets=self.junction_correction if self.measured else None,
            relieve_junctions=self.split.relieves_junctions,
            rate=rate,
        )
        self._last_accel = (tuple(members), out.accel)
        # The group's can_leave flags (advisory: a request is judged afresh), after the
        # law so that its models are not disturbed: on a change, and every so often.
        g = self.group
        if g.version != self._leave_flags_version or t - self._leave_flags_t >= LEAVE_FLAGS_PERIOD_S:
            g.update_leave_checks()
            self._leave_flags_version, self._leave_flags_t = g.version, t
        return out

    def _path_time_nearest(self, tau_from: float, span: float, position: np.ndarray) -> float:
        """The path time in [tau_from, tau_from + span] (every step; the earliest of equals)
        whose x_d is nearest `position`. Between the last step computed and the loss being
        seen, the arms ran on their last commands and the object went on along the path for
        at most `span`: the path is held where the object is, not dragged back to tau_from.
        By the root's position alone: where only its orientation or the parts' joints move,
        every point is as near, and tau_from is kept."""
        traj = self.law.trajectory
        taus = tau_from + np.arange(0.0, span + 0.5 * self.clock.dt, self.clock.dt)
        taus = taus[taus <= max(tau_from, traj.end_time)]
        dist = [float(np.sum((traj.sample(x).position - position) ** 2)) for x in taus]
        return float(taus[int(np.argmin(dist))])

    def correct_junctions(self, ns: int, step: dict) -> None:
        """`measured` mode: c += gain dt (f_I - u . f_sensed). The wrench sensed at a stamp answers the
        command of two steps before, so the first two steps of the law are not integrated."""
        if self._first_law_ns is None:
            self._first_law_ns = ns
        if not self.measured or ns - self._first_law_ns < 2 * self.clock.dt_ns:
            return
        dt = self.clock.dt * self.period_steps
        for (i, spec), source in zip(self.measured, self.junction_sources):
            js = self.law.junction_squeezes[i]
            sensed = float(js.axis @ step[source][1][:3])
            self.junction_correction[i] += spec.gain * dt * (spec.force - sensed)

    def _compensate(self, q: np.ndarray, v: np.ndarray, t: float, members: list[str]):
        """The command computed now takes effect `predict_delay_steps` later and is held
        for the period (`sample_mid_step`: it acts, on average, half a period after it
        takes effect). Evaluate the law there: the state predicted that far (the last
        commanded acceleration acting meanwhile) and x_d at that time, so that the error
        and the feed-forward refer to the same instant."""
        h = (self.predict_steps + (0.5 * self.period_steps if self.sample_mid_step else 0.0)) * self.clock.dt
        last = self._last_accel
        a = last[1] if last is not None and last[0] == tuple(members) else np.zeros_like(v)
        q = pin.integrate(self.law.model.model, q, v * h + 0.5 * h * h * a)
        return q, v + h * a, t + h
