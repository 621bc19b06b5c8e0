"""Mode and group-status names, defined once (docs/modes.md).

An arm module's control mode: `independent` (46), `joining` (still (46) until
the coordinator's first command), `cooperative` (44), `leaving` ((44) while its
share ramps to zero). `hold` names the safe fallback law (joint PD), not a mode, and
`grasp_hold` the fallback of an arm that carries the object when the coordinator
stops: (44) about the grasp pose where it began, with the last F_s.
The coordinator's view of an arm in the group: out, joining, cooperative, leaving,
and `lost` (out: its arm module stopped answering, docs/modes.md "A lost arm").
"""

from __future__ import annotations

COOPERATIVE = "cooperative"
INDEPENDENT = "independent"
JOINING = "joining"
LEAVING = "leaving"
HOLD = "hold"
GRASP_HOLD = "grasp_hold"
OUT = "out"
LOST = "lost"  # out of the group: its arm module is gone (liveliness lost, or its stamps stale)

ARM_MODES = (INDEPENDENT, JOINING, COOPERATIVE, LEAVING)
GROUP_STATUSES = (OUT, JOINING, COOPERATIVE, LEAVING, LOST)
IN_GROUP = (JOINING, COOPERATIVE, LEAVING)  # the statuses of a member
START_MODES = (COOPERATIVE, INDEPENDENT)

# What an arm module says of the coordinator's path (<arm>/path_time), for a coordinator
# that starts mid-run (docs/modes.md, "A coordinator restarted").
PATH_IDLE = "idle"  # no coordinator command used yet: a coordinator starts the path from 0
PATH_COMMANDED = "commanded"  # commanded now: another coordinator may not take over
PATH_HELD = "held"  # its coordinator was lost: the grasp is held at the path time of the last command
PATH_STATES = (PATH_IDLE, PATH_COMMANDED, PATH_HELD)
