"""Collision detection and resolution between the hand and the object (the paper's Algorithm 5).

Hand particles test only the object, never each other. A hand particle is in contact when its surface
gap ``|c_i − c_o| − r_i − r_o`` is below its epsilon (``epsilon.palm`` for the palm, the smaller
``epsilon.finger`` for the phalanges); the object's flag is "any hand particle in contact".

Resolution:

- the palm: Algorithm 5's cancellation ``F = −m·v/dt`` (in ``sim.forces``: the arm stops the palm);
- the phalanges are kinematic: their joints stop at the contact (``sim.fingers``);
- the object, when it is not held (``held``: the palm or the thumb, and an opposing finger, touch it —
  a force-closure proxy; while held in lift/carry the force transfer of ``sim.forces`` applies
  instead): the paper's cancellation ``F = −m·v/dt``, restricted to the part of its velocity that
  goes *into* a hand sphere (unilateral: a contact pushes, never pulls) and applied to the velocity it
  would have after this step, so gravity cannot push it in either. Explicit Euler has already fixed
  this step's move, so the test is speculative: from the gap after this move it removes only approach
  speed that would overrun it, for every hand sphere (one far away, or one the object leaves, gets
  nothing) — a falling object is caught by the sphere below it instead of first sinking in by a step.
  All hand spheres count as moving with the palm: the phalanges are kinematic and stop at the
  contact, so they block the object, they do not strike it. Contacts are resolved together (one
  Jacobi pass, summed per body as brax sums contacts).
"""

from __future__ import annotations

import numpy as np

from .names import HAND_PARTICLES, OBJECT_INDEX

N_HAND = len(HAND_PARTICLES)
THUMB = np.array([i for i, n in enumerate(HAND_PARTICLES) if n.startswith("thumb_")])
OPPOSING = np.array([i for i, n in enumerate(HAND_PARTICLES) if n != "palm" and not n.startswith("thumb_")])
# Columns 0..2 of the collided array are the palm and the thumb (they back the object), 3..14 the fingers.
_BACK = slice(0, THUMB.max() + 1)
_FRONT = slice(OPPOSING.min(), N_HAND)
assert list(THUMB) == [1, 2] and list(OPPOSING) == list(range(3, N_HAND))


def gaps_components(model, pos: np.ndarray) -> np.ndarray:
    """Surface gaps ``(B, 15)`` (m) of the hand particles to the object; ``pos``: ``(3, B, 16)``."""
    d = pos[:, :, :N_HAND] - pos[:, :, OBJECT_INDEX, None]
    d *= d
    out = d[0] + d[1]
    out += d[2]
    np.sqrt(out, out=out)
    out -= model.reach
    return out


def gaps(model, pos: np.ndarray) -> np.ndarray:
    """Surface gaps ``(B, 15)`` (m) of the hand particles to the object; ``pos``: ``(B, 16, 3)``."""
    return gaps_components(model, np.asarray(pos).transpose(2, 0, 1))


def contact_flags(model, gap: np.ndarray) -> np.ndarray:
    """``(B, 16)`` bool: hand particle within its epsilon; the last column (object): any of them."""
    out = np.empty((gap.shape[0], N_HAND + 1), dtype=bool)
    np.less(gap, model.eps, out=out[:, :N_HAND])
    out[:, N_HAND] = out[:, :N_HAND].any(axis=1)
    return out


def held(collided: np.ndarray) -> np.ndarray:
    """``(B,)`` bool, the force-closure proxy: the palm or the thumb, and at least one opposing finger,
    touch the object, so it is caught between them."""
    return collided[:, _BACK].any(axis=1) & collided[:, _FRONT].any(axis=1)


def may_reach(model, v_palm: np.ndarray, v_obj: np.ndarray, gap: np.ndarray) -> np.ndarray:
    """``(B,)`` bool: the object could reach a hand sphere within two steps, so
    :func:`cancel_into_hand` may act. ``v_palm``, ``v_obj``: ``(3, B)``; bound on the relative speed:
    |v_object| + |v_palm| + ``model.speed_bound`` (phalanges turning about the palm)."""
    speed = np.sqrt((v_obj * v_obj).sum(axis=0)) + np.sqrt((v_palm * v_palm).sum(axis=0)) + model.speed_bound
    return gap.min(axis=1) < speed * (2.0 * model.dt) + model.eps_max


def cancel_into_hand(
    pos: np.ndarray,
    vel: np.ndarray,
    gap: np.ndarray,
    obj_force: np.ndarray,
    palm_vel_next: np.ndarray,
    mass: np.ndarray,
    dt: np.ndarray,
) -> np.ndarray:
    """Force ``(3, n)`` (N) on the object that cancels its velocity into hand spheres.

    Component-first arrays: ``pos``, ``vel``: ``(3, n, 16)`` this step's positions and velocities;
    ``gap``: ``(n, 15)``; ``obj_force``: ``(3, n)`` the object's other forces this step;
    ``palm_vel_next``: ``(3, n)`` the palm's velocity after this step (all hand spheres move with it);
    ``mass``: ``(n,)`` object mass (kg); ``dt``: ``(n,)`` s.

    This step's moves are already fixed by explicit Euler (old velocities), so the contact acts on the
    next move: with ``g'`` the gap after this step's move (object and palm each moving by their current
    velocity; the hand spheres move with the palm), ``v'`` the object's velocity after it and
    ``u = (v' − v_palm') · n_i`` the normal approach speed (n_i from the sphere's centre to the
    object's), the part of u that would close more than the gap is removed:
    ``ΔF = −m · min(0, u + max(g', 0)/dt) · n_i / dt``. It only ever pushes the object out.
    """
    normal = pos[:, :, OBJECT_INDEX, None] - pos[:, :, :N_HAND]  # (3, n, 15)
    normal /= np.maximum(np.sqrt((normal * normal).sum(axis=0)), 1e-12)
    gap_next = (
        gap + (((vel[:, :, OBJECT_INDEX] - vel[:, :, 0])[:, :, None]) * normal).sum(axis=0) * dt[:, None]
    )
    v_pred = vel[:, :, OBJECT_INDEX] + obj_force * (dt / mass)
    rel = ((v_pred - palm_vel_next)[:, :, None] * normal).sum(axis=0)
    into = np.minimum(rel + np.maximum(gap_next, 0.0) / dt[:, None], 0.0)  # (n, 15)
    return -(mass / dt) * (into * normal).sum(axis=2)
