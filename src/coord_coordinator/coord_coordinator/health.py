"""The coordinator's /diagnostics status and the levels of /coordinator/group,
from its core's counters (ROS-free).

Coordinator levels:
- OK: computing the group's commands, or no cooperative group (nothing to coordinate);
- WARN: rejected input; contact states that could not join a step (StepSync dropped
  them: an arm lagging or skipping); the torque-limited QP fell back to G_P^+; an arm
  was dropped from the group without leaving it (it switched out or let go); an arm
  was lost (its module gone) and the rest carry on;
- ERROR: the group has members but a moving part has none of them (G loses rank,
  memo 2.1): no command can be computed; an arm was lost and the rest hold the
  object where it is (the path stopped), or no arm is left.

Group levels, per arm (the message layout is unchanged: `message` = status):
OK in any status; WARN for an arm dropped without leaving, a lost arm, and every
member while the path is held for a lost arm; ERROR for every member while the group
cannot be controlled (the case above).
"""

from __future__ import annotations

from collections.abc import Mapping

from coord_common.health import ERROR, OK, WARN, Health, count_text
from coord_common.modes import LOST
from coord_common.stamps import seconds
from coord_coordinator.coordinator import CoordinatorCore

DROPPED = "dropped"  # group notes of an arm dropped without its leave ramp (group.py)


def uncontrollable_parts(core: CoordinatorCore) -> list[str]:
    """The moving parts no member holds, when there are members."""
    members = core.members
    return core.parts_without_arm(members) if members else []


def group_levels(core: CoordinatorCore, status: Mapping[str, Mapping]) -> dict[str, int]:
    """A level per arm of group_status()."""
    stuck = bool(uncontrollable_parts(core))
    levels = {}
    for arm, st in status.items():
        if stuck and arm in core.members:
            levels[arm] = ERROR
        elif str(st.get("note", "")).startswith(DROPPED) or st.get("status") == LOST:
            levels[arm] = WARN
        elif core.group.hold_note and arm in core.members:
            levels[arm] = WARN
        else:
            levels[arm] = OK
    return levels


def coordinator_health(core: CoordinatorCore, rejected: Mapping[str, int], commands: int) -> Health:
    """`rejected`: rejections per topic; `commands`: steps it has sent commands for."""
    members = core.members
    h = Health("coordinator", f"coordinating {', '.join(members)}" if members else "no cooperative group")
    h.add("members", " ".join(members))
    status = core.group.group_status()
    for arm, st in status.items():
        h.add(f"group/{arm}", st["status"])
    h.add("group_version", core.group.version)
    h.add("steps_commanded", commands)
    h.add("last_step_s", seconds(core.last_stamp) if core.last_stamp is not None else None)
    h.add("state_source", core.state_source)
    h.add("distribution", core.method)
    h.add("weights", core.weights_mode)
    h.add("capacity_updates", core.capacity_updates)
    h.add("qp_fallbacks", core.qp_fallbacks)
    dropped = dict(core.sync.dropped)
    h.add("unsynced_states", sum(dropped.values()))
    h.add_all(dropped, "unsynced_states/")
    h.add("rejected", sum(rejected.values()))
    h.add_all(rejected, "rejected/")

    parts = uncontrollable_parts(core)
    if parts:
        h.error(f"no arm of the group holds part {', '.join(parts)}: G has no full rank, no command (memo 2.1)")
    if sum(rejected.values()):
        h.warn(f"rejected {sum(rejected.values())} messages ({count_text(rejected)})")
    if sum(dropped.values()):
        h.warn(f"{sum(dropped.values())} contact states could not join a step ({count_text(dropped)})")
    if core.qp_fallbacks:
        h.warn(f"the torque-limited QP was infeasible {core.qp_fallbacks} times (G_P^+ used)")
    gone = [a for a, st in status.items() if str(st["note"]).startswith(DROPPED)]
    if gone:
        h.warn(", ".join(f"{a} {status[a]['note']}" for a in gone))
    lost = [a for a, st in status.items() if st["status"] == LOST]
    h.add("lost", " ".join(lost))
    h.add("path", core.path.mode)
    h.add("stalled", " ".join(sorted(core.stalled)))
    h.add("stalls", len(core.stalls))
    if core.stalled:
        h.warn(f"{', '.join(sorted(core.stalled))} stalled: steps formed with a predicted state, the path at rest")
    h.add("path_time_s", core.path_time)
    h.add("start", core.start_blocked() or "started")
    if core.resumed is not None:  # started mid-run, where the arms held the grasp
        h.add("resumed_from_path_s", core.resumed["path_time"])
        h.add("resumed_at_s", core.resumed.get("time"))
    for a in lost:
        h.add(f"lost/{a}", core.lost.get(a, {}).get("outcome", ""))
    if lost:
        what = "; ".join(f"{a} lost ({core.lost.get(a, {}).get('why', '')})" for a in lost)
        if core.group.hold_note or not members:
            h.error(f"{what}: {core.group.hold_note or 'no arm is left in the group'}")
        else:
            h.warn(f"{what}: {', '.join(members)} carry on")
    return h
