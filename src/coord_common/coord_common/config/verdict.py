"""The verdict's bounds: when a run counts as failed (report.json's `verdict`,
computed by coord_eval.verdict from the report's own figures).

The defaults pass every shipped scenario with margin and fail a carry that has
clearly gone wrong. The loosest shipped scenario is three_arm_load_sharing with
P = I: 1.6 mm and 23 mrad at most, saturated on 15 % of its arm-steps (README,
"Outcomes", has each scenario's figures).
"""

from __future__ import annotations

from dataclasses import dataclass

from coord_common.config.readers import Bool, Integer, Number
from coord_common.config.schema import Section, key


@dataclass(frozen=True)
class VerdictSpec:
    """Bounds on a run's figures; any one exceeded fails the run (exit code 1)."""

    max_position_error_m: float = key(
        Number("m", positive=True),
        0.01,
        "largest object position error against its path, measured against the simulator (report "
        "`max_position_error_m`)",
        init_default=True,
    )
    max_orientation_error_rad: float = key(
        Number("rad", positive=True),
        0.1,
        "largest object orientation error (report `max_orientation_error_rad`)",
        init_default=True,
    )
    max_joint_error_rad: float = key(
        Number("rad", positive=True),
        0.05,
        "a parts-matching object: largest error of a revolute (or helical) object joint (report `joint_error_max`)",
        init_default=True,
    )
    max_joint_error_m: float = key(
        Number("m", positive=True),
        0.01,
        "a parts-matching object: largest error of a prismatic object joint (report `joint_error_max`)",
        init_default=True,
    )
    max_torque_saturation_fraction: float = key(
        Number(nonneg=True, maximum=1.0),
        0.25,
        "largest fraction of arm-steps with a torque clipped at its limit (report `torque_saturation_fraction`)",
        init_default=True,
    )
    max_missed_steps: int = key(
        Integer(minimum=0),
        0,
        "lockstep: most steps the bridge may take without every arm's command (report `missed_steps`)",
        init_default=True,
    )
    schedule_as_expected: bool = key(
        Bool(),
        True,
        "a scenario with a schedule: every event must end as its `expect` says (report `schedule_as_expected`)",
        init_default=True,
    )


VERDICT = Section.of(VerdictSpec)
