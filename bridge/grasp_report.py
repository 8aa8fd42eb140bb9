"""What a run's summary says about the grasp, as the physical hand made it.

The simulation's contacts include phalanges the physical hand may not have (a four-finger hand's
pinky) or joints no servo drives: those contacts are simulated only, and the summary names them
apart. Whether the grasp held is then judged on the contacts the hand can make (``sim.contact.held``:
the palm or the thumb, and an opposing finger), with the contacts it sensed by load counted in
(they are the simulation's input, ``sim.sensed``).
"""

from __future__ import annotations

import numpy as np

from sim.contact import held
from sim.names import FINGERS, HAND_PARTICLES, OBJECT_INDEX, PHASES, finger_joints


def makeable(hand) -> list[bool]:
    """For each hand particle: can the physical hand make a contact there? The palm always can (it
    is the hand's body); a phalanx can when its finger has a servo (a finger with no joint driven is
    one the hand does not have, as a four-finger hand's pinky). A phalanx whose own joint is not
    driven still moves with the joints before it, so it counts."""
    mapped = set(hand.mapped_joints)
    fingers = {f for f in FINGERS if any(j in mapped for j in finger_joints(f))}
    return [name == "palm" or name.split("_")[0] in fingers for name in HAND_PARTICLES]


def grasp_summary(hand, source) -> dict:
    """The summary's grasp fields for a run driven from a live simulation (``SimulationSource``)."""
    s = source.state
    col = [bool(c) for c in s.collided[0, : len(HAND_PARTICLES)]]
    can = makeable(hand)
    physical = [c and k for c, k in zip(col, can, strict=True)]
    holding = PHASES[int(s.phase[0])] in ("lift", "carry")
    return {
        "grasp": source.model.grasps[0].kind,
        "object_rise_m": float(s.pos[0, OBJECT_INDEX, 1] - source.model.object_start[0, 1]),
        "hand_contacts": [n for n, c in zip(HAND_PARTICLES, physical, strict=True) if c],
        "simulated_only_contacts": [
            n for n, c, k in zip(HAND_PARTICLES, col, can, strict=True) if c and not k
        ],
        "held_by_the_hand": holding and bool(held(np.array([*physical, any(physical)], dtype=np.bool_))),
    }
