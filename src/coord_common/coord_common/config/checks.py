"""Input checks: how far a message's stamp and values may stray before it is rejected."""

from __future__ import annotations

from dataclasses import dataclass

from coord_common.config.errors import ConfigError
from coord_common.config.readers import Context, Integer, Number
from coord_common.config.schema import Section, key


def _at_least_one(value: float, path: str, ctx: Context) -> None:
    if value < 1.0:
        raise ConfigError(path, f"must be >= 1 (a factor on a limit the law may reach), got {value:g}")


@dataclass(frozen=True)
class InputChecksSpec:
    """Bounds on every state and command a node takes in (docs/safety.md). Beyond them
    a message is rejected and logged, never clipped into use."""

    max_ahead_steps: int = key(
        Integer(minimum=1),
        5,
        "a stamp more than this many steps past its stream's last is held until the next ones confirm the jump",
        init_default=True,
    )
    confirm_messages: int = key(
        Integer(minimum=1),
        2,
        "consecutive messages that confirm a jump ahead (none of the old stream between)",
        init_default=True,
    )
    torque_reject_factor: float = key(
        Number(positive=True),
        2.0,
        "a torque (effort command, or the law's output from ψ and F_s) above this × the arm's limit is rejected; "
        "up to it, clipped to the limit",
        check=_at_least_one,
        init_default=True,
    )
    joint_limit_margin_rad: float = key(
        Number("rad", nonneg=True),
        0.1,
        "a joint state this far outside the joint's limits is rejected",
        init_default=True,
    )
    joint_velocity_reject_factor: float = key(
        Number(positive=True),
        2.0,
        "a joint velocity above this × the model's velocity limit is rejected",
        check=_at_least_one,
        init_default=True,
    )
    workspace_margin_m: float = key(
        Number("m", nonneg=True),
        0.1,
        "a contact state this far beyond the arm's reach from its base is rejected",
        init_default=True,
    )
    max_contact_speed_m_s: float = key(
        Number("m/s", positive=True), 3.0, "a contact state moving faster than this is rejected", init_default=True
    )
    max_contact_rate_rad_s: float = key(
        Number("rad/s", positive=True), 10.0, "a contact state turning faster than this is rejected", init_default=True
    )
    contact_jump_margin_m: float = key(
        Number("m", positive=True),
        0.01,
        "a contact state farther from the last one than max_contact_speed_m_s × the stamp gap plus this is rejected",
        init_default=True,
    )


INPUT_CHECKS = Section.of(InputChecksSpec)
