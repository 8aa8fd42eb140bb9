"""Finger closing and opening, with contact found inside the step (continuous collision detection).

Closing (phase ``close``): every flexion joint turns at ``hand.finger_rate`` toward its upper limit
until a phalanx in its subtree (its own or one it carries) touches the object, or it reaches the limit.
Abduction joints hold their value. Within one step the joints of a finger are processed proximal ->
intermediate -> distal, so a child moves from its parent's new angle.

No phalanx can step over the object, at any size or rate: when joint k turns by δ, every sphere centre
of its subtree moves on a circle about the joint axis, and in the finger's plane (see
``sim.kinematics``) its squared distance to the object centre is

    d²(δ) = A + B·cos δ + C·sin δ,   A = x_o² + |w|² + |v|²,  B = 2 w·v,  C = 2 w·v⊥

with v the sphere relative to the joint, v⊥ = v turned by +90° in the plane, w the joint relative to
the object's in-plane position and x_o the object's distance from the plane. The first δ ≥ 0 at which
d = r_s + r_o (entering, d² decreasing) is ``atan2(C, B) + acos((D² − A)/√(B² + C²))`` mod 2π; the
joint's step is clamped to the smallest such δ over its subtree, so the phalanx stops touching the
surface (gap 0). Everything is vectorised over batch × fingers; the only Python loop is over the
three levels of the chain.

Opening (phase ``release``): every finger joint moves back toward its rest value at the same rate.
The fingers are kinematic: their positions come from the chain, not from forces.
"""

from __future__ import annotations

import numpy as np

from .kinematics import ABDUCTION_INDEX, FLEXION_INDEX, finger_frames

_VALID = FLEXION_INDEX >= 0  # (5, 3) slots that are real phalanges / flexion joints
_VALID_FLAT = _VALID.reshape(-1)
# Flexion slot -> column of the 19 finger joints (0 for the missing slot; masked).
_FLEX_COL = np.maximum(FLEXION_INDEX, 0)
_FLEX_COL_VALID = FLEXION_INDEX[_VALID]  # (14,) in slot order == kinematics.FLEXION_JOINTS order
# Slot -> hand particle index (1..14); the missing slot points at the palm (masked).
_PARTICLE_OF_SLOT = np.zeros(15, dtype=np.int64)
_PARTICLE_OF_SLOT[_VALID_FLAT] = np.arange(1, 15)
# For level k, the spheres of joint k's subtree: slots (f, s) with s >= k.
_SUBTREE = [(np.arange(3) >= k)[None, :] & _VALID for k in range(3)]
_TWO_PI = 2.0 * np.pi
_LIMIT_TOL = 1e-9


def slot_flexion(finger_q: np.ndarray) -> np.ndarray:
    """``(B, 19)`` finger joints -> ``(B, 5, 3)`` flexion per (finger, phalanx) slot (0 where missing)."""
    return np.where(_VALID, finger_q[:, _FLEX_COL], 0.0)


def at_limit(model, finger_q: np.ndarray) -> np.ndarray:
    """``(B, 14)`` bool: flexion joint at (or beyond) its upper limit (kinematics.FLEXION_JOINTS order)."""
    return finger_q[:, _FLEX_COL_VALID] >= model.joint_max[:, _FLEX_COL_VALID] - _LIMIT_TOL


def joints_done(model, collided: np.ndarray, finger_q: np.ndarray) -> np.ndarray:
    """``(B, 14)`` bool: flexion joint finished closing — a phalanx of its subtree is in contact, or it
    is at its limit. ``collided``: ``(B, 16)`` contact flags."""
    c = (collided[:, _PARTICLE_OF_SLOT] & _VALID_FLAT).reshape(-1, 5, 3)
    sub2 = c[..., 2]
    sub1 = c[..., 1] | sub2
    sub0 = c[..., 0] | sub1
    subtree = np.stack([sub0, sub1, sub2], axis=-1).reshape(-1, 15)[:, _VALID_FLAT]
    return subtree | at_limit(model, finger_q)


def close_fingers(
    model, finger_q: np.ndarray, done: np.ndarray, obj_local: np.ndarray, active: np.ndarray
) -> np.ndarray:
    """One closing step: new ``(B, 19)`` finger joints.

    ``done``: ``(B, 14)`` joints that must not move (from :func:`joints_done`); ``obj_local``:
    ``(B, 3)`` the object centre in the palm frame (m); ``active``: ``(B,)`` scenarios that close.
    """
    delta = (model.finger_rate * model.dt)[:, None]
    frames = finger_frames(model.base_rotation, finger_q[:, ABDUCTION_INDEX])  # (B, 5, 3, 3)
    rel = obj_local[:, None, :] - model.base  # (B, 5, 3)
    coords = (rel[:, :, None, :] @ frames)[:, :, 0, :]  # (B, 5, 3): x, a, b in the finger's frame
    xo2 = coords[..., 0, None] ** 2
    ao, bo = coords[..., 1], coords[..., 2]
    reach = model.slot_radius + model.object_radius[:, None, None]
    d2 = reach * reach  # (B, 5, 3)
    flex = slot_flexion(finger_q)
    done_slot = np.ones((finger_q.shape[0], 15), dtype=bool)
    done_slot[:, _VALID_FLAT] = done
    moving = active[:, None, None] & ~done_slot.reshape(-1, 5, 3)
    upper = np.where(_VALID, model.joint_max[:, _FLEX_COL], 0.0)
    mp, mj = model.planar_particle, model.planar_joint
    for k in range(3):
        if not moving[..., k].any():
            continue
        phi = np.cumsum(flex, axis=-1)
        c, s = np.cos(phi), np.sin(phi)
        pa = (mp @ c[..., None])[..., 0]  # sphere centres, in-plane (B, 5, 3)
        pb = (mp @ s[..., None])[..., 0]
        ja = (mj[..., k, :] * c).sum(axis=-1)  # joint k, in-plane (B, 5)
        jb = (mj[..., k, :] * s).sum(axis=-1)
        va, vb = pa - ja[..., None], pb - jb[..., None]
        wa, wb = (ja - ao)[..., None], (jb - bo)[..., None]
        a_ = xo2 + wa * wa + wb * wb + va * va + vb * vb
        b_ = 2.0 * (wa * va + wb * vb)
        c_ = 2.0 * (wb * va - wa * vb)
        amp = np.sqrt(b_ * b_ + c_ * c_)
        kappa = (d2 - a_) / np.maximum(amp, 1e-300)
        entry = np.mod(np.arctan2(c_, b_) + np.arccos(np.clip(kappa, -1.0, 1.0)), _TWO_PI)
        inside = a_ + b_ <= d2
        cand = np.where(inside, 0.0, np.where(kappa >= -1.0, entry, np.inf))
        allowed = np.where(_SUBTREE[k], cand, np.inf).min(axis=-1)  # (B, 5)
        step = np.minimum(np.minimum(delta, allowed), np.maximum(upper[..., k] - flex[..., k], 0.0))
        flex[..., k] += np.where(moving[..., k], step, 0.0)
    out = finger_q.copy()
    out[:, _FLEX_COL_VALID] = flex.reshape(-1, 15)[:, _VALID_FLAT]
    return out


def open_fingers(model, finger_q: np.ndarray, active: np.ndarray) -> np.ndarray:
    """One opening step: every finger joint moves toward its rest value by at most finger_rate·dt."""
    delta = (model.finger_rate * model.dt)[:, None]
    move = np.clip(model.joint_rest - finger_q, -delta, delta)
    return finger_q + np.where(active[:, None], move, 0.0)
