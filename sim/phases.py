"""The phases of a grasp, advanced per scenario from the state's own flags (the paper's Algorithm 1
with the grasp's order: approach, close, lift, carry, release).

- approach -> close when the palm is in contact (a pinch: when the object is at the pinch point, or any
  hand sphere touches it; ``sim.grasp``);
- close -> lift when every flexion joint is done (its subtree touches the object or it is at its
  limit: "all hand particles collided"); the palm height is kept as ``lift_start``;
- lift -> carry when the palm has risen ``hand.lift_height``; the arm's target becomes
  ``hand.carry_to`` (or where the palm is: hover);
- close/lift/carry -> release at ``release_at`` (the arm holds the palm where it is if it had no
  target yet; the fingers open).

With a recording (``p.motion``, :func:`advance_motion`) the phases are derived from what the hand
does, and only go forward:

- approach -> close when a hand sphere touches the object (a pinch may never bring the palm to it);
- close -> lift when the object is held (``contact.held``) and the palm rises (faster than
  ``RISE_SPEED``); ``lift_start`` is kept;
- lift -> carry when the palm has risen ``hand.lift_height``;
- lift/carry -> release when the recorded hand opens (its flexions are on average ``OPEN_RAD`` more
  open than the simulated ones, which the object stops), or the object is no longer held: the
  object, never attached, falls. ``release_at`` is not used.

The arm's target (``arm_target``) is the recorded palm position at every step.
"""

from __future__ import annotations

import math

from . import contact, fingers, grasp
from .infra.jit import copy1, jit
from .kinematics import FINGER_Q0, FLEXION_COLUMN
from .names import OBJECT_INDEX
from .state import APPROACH, CARRY, CLOSE, LIFT, RELEASE

RISE_SPEED = 0.005  # m/s: a held object is being lifted when the palm rises faster than this
OPEN_RAD = 0.03  # rad: a recorded hand this much more open (mean over the flexions) lets go


@jit(inline=True)
def advance(p, s, n, b, palm, done):
    """The phase of scenario ``b`` for this step, and whether its fingers close in it. Writes the new
    state's ``lift_start`` and ``arm_target``; ``palm``: its position; ``done`` (3, 5): the finger
    joints that have finished closing (filled while closing)."""
    ph = s.phase[b]
    n.lift_start[b] = s.lift_start[b]
    copy1(n.arm_target[b], s.arm_target[b])
    if ph == APPROACH and (
        s.collided[b, 0]  # a pinch: once the object is at its pinch point, or a hand sphere touches it
        or (p.pinch and (s.collided[b, OBJECT_INDEX] or grasp.at_pinch(p, s.rot[b], s.pos[b])))
    ):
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


@jit  # not inlined (as sim.step._tracked_motion)
def advance_motion(p, s, n, b, palm, vp, m):
    """The phase of scenario ``b`` following a recording (``m``: its pose for this step). Writes the
    new state's ``lift_start`` and ``arm_target`` (the recorded palm position)."""
    ph = s.phase[b]
    n.lift_start[b] = s.lift_start[b]
    for i in range(3):
        n.arm_target[b, i] = m[i]
    held = contact.held(s.collided[b])
    if ph == APPROACH and s.collided[b, OBJECT_INDEX]:
        ph = CLOSE
    if ph == CLOSE and held and vp[1] > RISE_SPEED:
        ph = LIFT
        n.lift_start[b] = palm[1]
    if ph == LIFT and palm[1] - n.lift_start[b] >= p.lift_height:
        ph = CARRY
    if (ph == LIFT or ph == CARRY) and not (held and not _opens(s.q[b, FINGER_Q0:], m[FINGER_Q0:])):
        ph = RELEASE
    return ph


@jit(inline=True)
def _opens(fq, goal):
    """The recorded flexions ``goal`` are on average more than OPEN_RAD more open than ``fq``."""
    total = 0.0
    for n in range(FLEXION_COLUMN.shape[0]):
        j = FLEXION_COLUMN[n]
        total += goal[j] - fq[j]
    return total < -OPEN_RAD * FLEXION_COLUMN.shape[0]
