"""A scenario's schedule (`schedule:` in the YAML), without middleware: which
events are due at a sim time, and the bookkeeping of their outcomes. The
sequencer node turns each due event into a tool target, a gripper call or a
set_cooperative call."""

from __future__ import annotations

from dataclasses import dataclass

import pinocchio as pin

from coord_common.cell import target_pose
from coord_common.config import EventSpec, Scenario
from coord_common.health import Health


@dataclass
class Outcome:
    time: float  # sim time the event was sent
    arm: str
    action: str
    value: str
    expect: str  # ok | refused
    success: bool | None = None  # None while the call is in flight
    message: str = ""

    @property
    def as_expected(self) -> bool:
        return self.success is not None and self.success == (self.expect == "ok")

    def report_entry(self) -> dict:
        """The outcome as report.json's `schedule_events` lists it."""
        return {
            "time": self.time,
            "arm": self.arm,
            "action": self.action,
            "value": self.value,
            "expect": self.expect,
            "success": bool(self.success),
            "message": self.message,
        }


class Sequence:
    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.events = list(scenario.schedule)
        self.next = 0
        self.outcomes: list[Outcome] = []

    def due(self, t: float) -> list[EventSpec]:
        """Events whose time has come by sim time t, each once, in order."""
        out = []
        while self.next < len(self.events) and self.events[self.next].time <= t + 1e-12:
            out.append(self.events[self.next])
            self.next += 1
        return out

    def target_of(self, event: EventSpec) -> pin.SE3:
        return target_pose(self.scenario, event.value, event.time)

    def record(self, t: float, event: EventSpec) -> Outcome:
        value = "pose" if event.action == "target" else str(event.value).lower()
        o = Outcome(t, event.arm, event.action, value, event.expect)
        self.outcomes.append(o)
        return o

    @property
    def finished(self) -> bool:
        """Every event sent and answered."""
        return len(self.outcomes) == len(self.events) and all(o.success is not None for o in self.outcomes)


def sequencer_health(seq: Sequence, clock_seen: bool) -> Health:
    """The sequencer's /diagnostics status: OK while the schedule plays as the scenario
    expects; WARN once an outcome was not the scenario's `expect` (a refusal where a
    success was expected, or the reverse, or a call that could not be made). It has no
    ERROR state: a failed event is the scenario's to judge (sequencer/events)."""
    answered = [o for o in seq.outcomes if o.success is not None]
    unexpected = [o for o in answered if not o.as_expected]
    if seq.finished:
        state = "schedule done"
    elif clock_seen:
        state = "playing the schedule"
    else:
        state = "waiting for /clock"
    h = Health("schedule", f"{state}: {len(answered)} of {len(seq.events)} events answered")
    h.add("events", len(seq.events))
    h.add("sent", len(seq.outcomes))
    h.add("answered", len(answered))
    h.add("in_flight", len(seq.outcomes) - len(answered))
    h.add("unexpected", len(unexpected))
    if unexpected:
        o = unexpected[-1]
        h.add("last_unexpected", f"t = {o.time:.3f} s {o.arm} {o.action} {o.value}: {o.message}")
        h.warn(f"{len(unexpected)} events not as the scenario expects (last: {o.arm} {o.action} at {o.time:.3f} s)")
    return h
