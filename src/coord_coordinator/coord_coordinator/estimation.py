"""Where the coordinator's object state comes from: the seam a new estimator
plugs into (memo 3.4: the coordinator needs no access to the arms' states, only
to the contact states they report).

- `ContactEstimator`: the object's state from the grasping arms' tool frames: a
  rigid object's root, or a parts-matching object's root and joint coordinates
  (each from the relative pose of the grasps on its two parts) and xd as the
  least-squares solution of v_cont = G^T xd (docs/parts.md).
- `ExternalOdometry`: an external estimate of a rigid object, e.g. motion capture on /object/odom.
"""

from __future__ import annotations

from collections.abc import Container

import numpy as np
import pinocchio as pin

from coord_common.object_model import (
    ObjectModel,
    estimate_parts_state,
    estimate_root_state,
    root_configuration,
    root_velocity_from_world,
)

Contacts = dict[str, tuple[pin.SE3, np.ndarray]]  # source -> (pose, world-axes twist)
OBJECT_SOURCE = "/object"  # the external estimate's name among the step's sources (no arm can be named so)


class ContactEstimator:
    source = "contact_odom"
    sources: tuple[str, ...] = ()  # beyond the members' contact states

    def __init__(self):
        self._last_q: np.ndarray | None = None  # a joint's turn is taken nearest its last estimate

    def estimate(self, contacts: Contacts, members: list[str], model: ObjectModel, predicted: Container[str] = ()):
        """(q, v) of the object model from the members' contact states of one step. A rigid
        object's from the measured ones alone when some are `predicted` (a stalled member's);
        a part's joint needs both its grasps, so with joints the predictions are used."""
        poses, twists = [contacts[a][0] for a in members], [contacts[a][1] for a in members]
        if model.nj == 0:
            keep = [i for i, a in enumerate(members) if a not in predicted] or list(range(len(members)))
            placements = model.grasp_placements()
            return estimate_root_state(
                [poses[i] for i in keep], [twists[i] for i in keep], [placements[i] for i in keep]
            )
        q, v = estimate_parts_state(model, poses, twists, self._last_q)
        self._last_q = q
        return q, v


class ExternalOdometry:
    source = "object_odom"
    sources = (OBJECT_SOURCE,)

    def estimate(self, contacts: Contacts, members: list[str], model: ObjectModel, predicted: Container[str] = ()):
        if model.nj:
            raise ValueError("object_odom gives the root alone: an object with joints needs state_source contact_odom")
        X, tw = contacts[OBJECT_SOURCE]
        return root_configuration(X.translation, X.rotation), root_velocity_from_world(X.rotation, tw[:3], tw[3:])


def make_estimator(source: str):
    if source == "contact_odom":
        return ContactEstimator()
    if source == "object_odom":
        return ExternalOdometry()
    raise ValueError(f"state_source must be contact_odom or object_odom, got {source!r}")
