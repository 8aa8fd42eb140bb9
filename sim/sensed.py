"""What the physical hand senses, as an input of the step: the joints its servos hold, the phalanges
that touch.

A servo hand driven from the simulation (``bridge.drive``) can meet an object the simulation does not
see where it is (a real object larger than the simulated one, a finger pressed early): its servo's
load passes the threshold and the bridge stops that finger. :class:`Sensed` carries that back into the
next step, so the simulation describes the grasp the physical hand is making:

- ``q`` (B, 25) rad: the angle each joint is held at, as measured from its servos; NaN where nothing
  holds it. A held flexion joint is not closed beyond its held angle (:func:`hold_joints`); it may open.
  Only flexion joints are held (the physical form of the paper's "rotate until collided"); the other
  entries are ignored.
- ``touch`` (B, 15) bool: hand particles (``names.HAND_PARTICLES``) the physical hand senses in
  contact. They count as in contact (``State.collided``) for the force transfer and the grasp's
  judgement from that step on (:func:`add_touches`), as the paper's "collided" flags do.

Neither applies in the release phase: the hand lets go. An input of all NaN and False changes
nothing. Steps without an input (``None``) are compiled without these branches.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .infra.jit import jit
from .kinematics import FINGER_Q0, FLEXION_COLUMN
from .names import HAND_PARTICLES, JOINTS, OBJECT_INDEX


class Sensed(NamedTuple):
    """The physical hand's input to a step, one row per scenario of the batch."""

    q: np.ndarray  # (B, 25) rad, names.JOINTS order: held-at angles, NaN = free
    touch: np.ndarray  # (B, 15) bool, names.HAND_PARTICLES order: sensed in contact


def no_sensing(batch: int) -> Sensed:
    """An input that holds nothing and senses no contact (a dry-run before any load)."""
    touch = np.zeros((batch, len(HAND_PARTICLES)), dtype=np.bool_)
    return Sensed(np.full((batch, len(JOINTS)), np.nan), touch)


def as_sensed(sensed: Sensed, batch: int) -> Sensed:
    """``sensed`` in the compiled step's layout, its shapes checked (ValueError names the field)."""
    q = np.ascontiguousarray(sensed.q, dtype=np.float64)
    touch = np.ascontiguousarray(sensed.touch, dtype=np.bool_)
    for name, a, shape in (("q", q, (batch, len(JOINTS))), ("touch", touch, (batch, len(HAND_PARTICLES)))):
        if a.shape != shape:
            raise ValueError(f"sensed.{name} must have shape {shape}, got {a.shape}")
    return Sensed(q, touch)


@jit
def hold_joints(p, held, fq):
    """Flexion joints of ``fq`` (the 19 finger joints after this step's motion) that would be closed
    beyond their held angle in ``held`` (25,) are set to it (within the joint's limits). Returns
    whether any changed."""
    changed = False
    for n in range(FLEXION_COLUMN.shape[0]):
        j = FLEXION_COLUMN[n]
        h = held[FINGER_Q0 + j]
        if h == h:  # not NaN
            h = min(max(h, p.joint_min[j]), p.joint_max[j])
            if fq[j] > h:
                fq[j] = h
                changed = True
    return changed


@jit
def add_touches(touch, col):
    """The sensed contacts ``touch`` (15,) join the contact flags ``col`` (16,; the object's last)."""
    for i in range(touch.shape[0]):
        if touch[i]:
            col[i] = True
            col[OBJECT_INDEX] = True
