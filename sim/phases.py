"""The phases of a grasp, advanced per scenario from the state's own flags (the paper's Algorithm 1
with the grasp's order: approach, close, lift, carry, release).

- approach -> close when the palm is in contact;
- close -> lift when every flexion joint is done (its subtree touches the object or it is at its
  limit: "all hand particles collided"); the palm height is kept as ``lift_start``;
- lift -> carry when the palm has risen ``hand.lift_height``; the arm's target becomes
  ``hand.carry_to`` (or where the palm is: hover);
- close/lift/carry -> release at ``release_at`` (the arm holds the palm where it is if it had no
  target yet; the fingers open).
"""

from __future__ import annotations

import math

from . import fingers
from .infra.jit import copy1, jit
from .kinematics import FINGER_Q0
from .state import APPROACH, CARRY, CLOSE, LIFT, RELEASE


@jit(inline=True)
def advance(p, s, n, b, palm, done):
    """The phase of scenario ``b`` for this step, and whether its fingers close in it. Writes the new
    state's ``lift_start`` and ``arm_target``; ``palm``: its position; ``done`` (3, 5): the finger
    joints that have finished closing (filled while closing)."""
    ph = s.phase[b]
    n.lift_start[b] = s.lift_start[b]
    copy1(n.arm_target[b], s.arm_target[b])
    if ph == APPROACH and s.collided[b, 0]:
        ph = CLOSE
    closing = False
    if ph == CLOSE:
        fingers.done_levels(p, s.collided[b], s.q[b, FINGER_Q0:], done)
        if fingers.all_done(done):
            ph = LIFT
            n.lift_start[b] = palm[1]
        else:
            closing = True
    if ph == LIFT and palm[1] - n.lift_start[b] >= p.lift_height:
        ph = CARRY
        hover = math.isnan(p.carry_to[0])
        for i in range(3):
            n.arm_target[b, i] = palm[i] if hover else p.carry_to[i]
    if CLOSE <= ph <= CARRY and s.t[b] + 0.5 * p.dt >= p.release_at:
        if math.isnan(n.arm_target[b, 0]):
            copy1(n.arm_target[b], palm)
        closing = False
        ph = RELEASE
    return ph, closing
