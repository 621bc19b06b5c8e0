"""The bridge's /diagnostics status, from its counters (ROS-free): what a driver
reports of the hardware it drives.

Levels:
- OK: waiting for its peers, stepping, or done, with nothing below;
- WARN: lockstep steps taken without every arm's command (command_timeout_s), rejected
  commands, torques clipped to the actuator limits, non-finite torques refused, or a
  watchdog trip (an arm held after its commands stopped) that has since recovered;
- ERROR: an arm is held now because its commands stopped (the watchdog): the cell
  is not being controlled.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from coord_common.health import Health, count_text
from coord_sim_bridge.driver import DriverStandIn


def bridge_health(
    counters: Mapping[str, Any],
    driver: DriverStandIn,
    rejected: Mapping[str, int],
    started: bool,
    n_steps: int,
    timing: str,
) -> Health:
    """`counters`: SimBridgeNode.diagnostics() (what summary_file gets at the end)."""
    k, done = counters["steps"], counters["done"]
    state = "done" if done else (f"stepping ({timing})" if started else "waiting for its peers")
    h = Health("hardware stand-in", f"{state}: step {k} of {n_steps}")
    h.add("timing", timing)
    h.add("started", started)
    h.add("n_steps", n_steps)
    wall = counters.get("wall_time_s") or 0.0
    h.add("steps_per_s", k / wall if wall > 0 else None)
    h.add("rejected_commands", sum(rejected.values()))
    h.add_all(rejected, "rejected/")
    h.add_all({key: v for key, v in counters.items() if key != "rejected_commands"})
    for arm, d in driver.arms.items():
        h.add(f"holding/{arm}", d.holding)

    missed = counters.get("missed_steps") or 0
    if missed:
        h.warn(f"{missed} steps taken without every arm's command (timeout)")
    if sum(rejected.values()):
        h.warn(f"rejected {sum(rejected.values())} commands ({count_text(rejected)})")
    if counters.get("saturated_steps"):
        h.warn(f"torques clipped to the actuator limits in {counters['saturated_steps']} arm-steps")
    if counters.get("nonfinite_commands"):
        h.warn(f"{counters['nonfinite_commands']} non-finite torques refused")
    for arm, d in driver.arms.items():
        if d.command is None and d.held_steps:
            h.error(f"{arm} held: no command from it yet")
        elif d.holding and d.watchdog_trips:
            h.error(f"{arm} held: its commands stopped (watchdog {d.watchdog_steps} steps)")
        elif d.watchdog_trips:
            h.warn(f"{arm}: watchdog tripped {d.watchdog_trips} times, {d.held_steps} steps held")
    return h
