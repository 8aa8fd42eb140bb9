"""The names every part of graspbridge shares: fingers, particles, degrees of freedom, phases.

Order matters: arrays are indexed in exactly these orders (particles along axis 1 of the state,
joints along the last axis of ``q``), and log columns follow them.
"""

from __future__ import annotations

FINGERS: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky")

# The paper's phalanges. The thumb has no distal.
PHALANGES: tuple[str, ...] = ("proximal", "intermediate", "distal")


def finger_phalanges(finger: str) -> tuple[str, ...]:
    """The phalanges a finger has, from the palm outwards."""
    return PHALANGES[:2] if finger == "thumb" else PHALANGES


# 15 hand particles: the palm, then each finger from the palm outwards.
HAND_PARTICLES: tuple[str, ...] = (
    "palm",
    *(f"{finger}_{phalanx}" for finger in FINGERS for phalanx in finger_phalanges(finger)),
)
OBJECT = "object"
# All particles of one scenario: the 15 hand particles, then the object (index 15).
PARTICLES: tuple[str, ...] = (*HAND_PARTICLES, OBJECT)
PALM_INDEX = 0
OBJECT_INDEX = len(HAND_PARTICLES)

PALM_JOINTS: tuple[str, ...] = ("palm_tx", "palm_ty", "palm_tz", "palm_rx", "palm_ry", "palm_rz")


def finger_joints(finger: str) -> tuple[str, ...]:
    """A finger's degrees of freedom: proximal x and y, intermediate x, distal x (not the thumb)."""
    joints = [f"{finger}_proximal_x", f"{finger}_proximal_y", f"{finger}_intermediate_x"]
    if finger != "thumb":
        joints.append(f"{finger}_distal_x")
    return tuple(joints)


FINGER_JOINTS: tuple[str, ...] = tuple(j for finger in FINGERS for j in finger_joints(finger))
# The 25 degrees of freedom: palm translation, palm rotation, then the finger joints.
JOINTS: tuple[str, ...] = PALM_JOINTS + FINGER_JOINTS
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINTS)}

# Phases of a grasp, in the order they happen. Stored in the state as an index into this tuple.
PHASES: tuple[str, ...] = ("approach", "close", "lift", "carry", "release")

assert len(HAND_PARTICLES) == 15
assert len(JOINTS) == 25
