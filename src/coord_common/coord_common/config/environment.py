"""The simulated cell: the simulator's settings and the static environment."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coord_common.config.hardware import CLOCK, ClockSpec
from coord_common.config.readers import Bool, Integer, Nullable, Vector
from coord_common.config.schema import Key, Section, key


@dataclass(frozen=True)
class SimSpec:
    solver_iterations: int = key(Integer(minimum=1), 50, "PyBullet constraint solver iterations")
    gui: bool = key(Bool(), False, "PyBullet GUI")
    substeps: int = key(
        Integer(minimum=1),
        1,
        "physics substeps per control step, the torque held over all of them: PyBullet's semi-implicit Euler "
        "advances positions with the step's end velocity, an error a real arm does not have; more substeps "
        "integrate closer to the continuous plant (each costs about 40 µs with two arms)",
        init_default=True,
    )
    clock: ClockSpec = field(
        default=ClockSpec(),
        metadata={"key": Key(CLOCK, {}, "the stand-in driver's stamps: base, per-arm skew, jitter (docs/hardware.md)")},
    )


@dataclass(frozen=True)
class TableSpec:
    """A static box the object can rest on (the only collision in the cell)."""

    size: np.ndarray = key(Vector(3, "m", positive=True), doc="extents")
    position: np.ndarray = key(Vector(3, "m"), doc="centre in the world")  # centre, world


SIM = Section.of(SimSpec)
TABLE = Section.of(TableSpec)
ENVIRONMENT = Section(
    {"table": Key(Nullable(TABLE), None, "a static box the object can rest on; the only collision in the cell")}
)
