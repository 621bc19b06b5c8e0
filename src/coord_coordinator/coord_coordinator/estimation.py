"""Where the coordinator's object state comes from: the seam a new estimator
plugs into (memo 3.4: the coordinator needs no access to the arms' states, only
to the contact states they report).

- `ContactEstimator`: the object's root state from the grasping arms' tool frames.
- `ExternalOdometry`: an external estimate, e.g. motion capture on /object/odom.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coord_common.object_model import (
    ObjectModel,
    estimate_root_state,
    root_configuration,
    root_velocity_from_world,
)

Contacts = dict[str, tuple[pin.SE3, np.ndarray]]  # source -> (pose, world-axes twist)
OBJECT_SOURCE = "/object"  # the external estimate's name among the step's sources (no arm can be named so)


class ContactEstimator:
    source = "contact_odom"
    sources: tuple[str, ...] = ()  # beyond the members' contact states

    def estimate(self, contacts: Contacts, members: list[str], model: ObjectModel):
        """(q, v) of the object model from the members' contact states of one step."""
        return estimate_root_state(
            [contacts[a][0] for a in members], [contacts[a][1] for a in members], model.grasp_placements()
        )


class ExternalOdometry:
    source = "object_odom"
    sources = (OBJECT_SOURCE,)

    def estimate(self, contacts: Contacts, members: list[str], model: ObjectModel):
        X, tw = contacts[OBJECT_SOURCE]
        return root_configuration(X.translation, X.rotation), root_velocity_from_world(X.rotation, tw[:3], tw[3:])


def make_estimator(source: str):
    if source == "contact_odom":
        return ContactEstimator()
    if source == "object_odom":
        return ExternalOdometry()
    raise ValueError(f"state_source must be contact_odom or object_odom, got {source!r}")
