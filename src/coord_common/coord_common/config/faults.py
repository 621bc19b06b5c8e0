"""What the arm side does when a peer fails (issue 15): the torque slew limit and the grasp hold."""

from __future__ import annotations

from dataclasses import dataclass

from coord_common.config.readers import Number
from coord_common.config.schema import Section, key


@dataclass(frozen=True)
class FaultResponseSpec:
    """The torque slew limit of the arm modules and of the bridge (as a driver), and the
    gains of the grasp hold an arm module falls back to when the coordinator's commands
    stop (docs/safety.md, docs/hardware.md)."""

    torque_slew_Nm: float = key(
        Number("N·m", positive=True),
        1.0,
        "the largest change of any joint's torque from one step to the next (per step of dt; behind a slower "
        "driver, per driver cycle), in what an arm module commands and what the bridge applies; "
        "1 N·m per 1 ms step is libfranka's torque rate limit, 1000 N·m/s",
        init_default=True,
    )
    grasp_hold_kp: float = key(
        Number("1/s²", nonneg=True),
        400.0,
        "the grasp hold's K_p: ψ = −K_p e − K_v ė about the contact frame's pose where the hold began",
        init_default=True,
    )
    grasp_hold_kv: float = key(
        Number("1/s", nonneg=True),
        40.0,
        "the grasp hold's K_v (critically damped with the default K_p)",
        init_default=True,
    )


FAULT_RESPONSE = Section.of(FaultResponseSpec)
