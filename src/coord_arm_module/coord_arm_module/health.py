"""The arm module's /diagnostics status from its core's counters (ROS-free).

Levels:
- OK: commanding the arm with (44) or (46), or waiting to start;
- WARN: it has held (the grasp hold, or the joint hold with gravity compensation:
  the coordinator's command was stale, timed out or the coordinator was lost, or a
  law gave a non-finite torque), rejected input, or ignored a group notice that
  contradicts its own state; the slew limit cut a torque step
  (`slew_limited_steps`, docs/safety.md);
- ERROR: its last step used a hold law, for another reason than the start of a
  run (realtime's first states come before any command): it is not doing its job.
"""

from __future__ import annotations

from collections.abc import Mapping

from coord_arm_module.arm_module import HOLD_BEFORE_FIRST_COMMAND, ArmModuleCore
from coord_common.health import Health, count_text
from coord_common.modes import GRASP_HOLD, HOLD
from coord_common.stamps import seconds


def arm_module_health(
    core: ArmModuleCore,
    rejected: Mapping[str, int],
    commanding: bool,
    states: int,
    coordinator_alive: bool | None = None,
) -> Health:
    """`rejected`: rejections per topic; `commanding`: the effort publisher exists
    (the coordinator was seen); `states`: joint states taken; `coordinator_alive`:
    the coordinator's liveliness as the node sees it (None: not watched)."""
    h = Health("arm module", "commanding" if commanding else "waiting for the coordinator")
    h.add("arm", core.arm)
    h.add("control_mode", core.control_mode)
    h.add("law", core.mode)
    h.add("grasped", core.grasped)
    h.add("commanding", commanding)
    h.add("joint_states", states)
    h.add("last_state_s", seconds(core.last_state_ns) if core.last_state_ns is not None else None)
    ages = core.command_ages
    h.add("steps_commanded", sum(ages.values()))
    h.add("command_age_max_steps", max(ages) if ages else None)
    holds = dict(core.hold_steps)
    h.add("held_steps", sum(holds.values()))
    for reason, n in holds.items():
        h.add(f"held/{reason}", n)
    h.add("ignored_group_notices", core.ignored_notices)
    h.add("coordinator_alive", coordinator_alive)
    h.add("slew_limited_steps", core.slew_limited_steps)
    h.add("torque_slew_Nm", core.slew.max_step)
    holds_now = core.grasp_holds
    h.add("grasp_holds", len(holds_now))
    h.add("grasp_hold_steps", sum(g["steps"] for g in holds_now))
    if holds_now:
        g = holds_now[-1]
        h.add("grasp_hold_last_from_s", g["from_s"])
        h.add("grasp_hold_last_to_s", g["to_s"])
        h.add("grasp_hold_last_steps", g["steps"])
        h.add("grasp_hold_last_reason", g["reason"])
    h.add("rejected", sum(rejected.values()))
    h.add_all(rejected, "rejected/")

    if states == 0:
        h.ok_message = "waiting for joint states" if commanding else h.ok_message
    degraded = {r: n for r, n in holds.items() if r != HOLD_BEFORE_FIRST_COMMAND}
    if core.mode == GRASP_HOLD:
        h.error(f"holding the grasp: {holds_now[-1]['reason']} ({count_text(degraded)} steps held)")
    elif core.mode == HOLD and degraded:
        h.error(f"holding position ({count_text(degraded)} steps held)")
    elif degraded:
        h.warn(f"held {sum(degraded.values())} steps ({count_text(degraded)})")
    if rejected and sum(rejected.values()):
        h.warn(f"rejected {sum(rejected.values())} messages ({count_text(rejected)})")
    if core.slew_limited_steps:
        h.warn(f"the torque slew limit ({core.slew.max_step:g} N·m per step) cut {core.slew_limited_steps} steps")
    if core.ignored_notices:
        h.warn(f"ignored {core.ignored_notices} group notices that contradict the gripper's state")
    return h
