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
surface (gap 0). A sphere already touching (within 1 µm) blocks its joint only if the turn moves it
inward (d(d²)/dδ = C < 0 at δ = 0). The exact angle is computed only for spheres that can touch
within the step (the minimum of d² over [0, Δ] is at an end or, if the derivative changes sign inside,
A − √(B² + C²)). Everything is vectorised over batch × fingers, arrays level-first (3 levels, n, 5
fingers); the only Python loop is over the three levels of the chain.

Opening (phase ``release``): every finger joint moves back toward its rest value at the same rate.
The fingers are kinematic: their positions come from the chain, not from forces.
"""

from __future__ import annotations

import numpy as np

from .kinematics import (
    FLEXION_INDEX,
    abduction,
    flexion_levels,
    frame_columns,
    levels_to_hand,
    planar_from,
    with_flexion_levels,
)

_VALID = FLEXION_INDEX >= 0  # (5, 3) slots that are real phalanges / flexion joints
_FLEX_COL_VALID = FLEXION_INDEX[_VALID]  # (14,) columns of the 19 finger joints, slot order
_TWO_PI = 2.0 * np.pi
_LIMIT_TOL = 1e-9
# A sphere within _TOUCH_TOL (1 µm, in Model.touch2_lf) of the surface counts as touching: at an exact
# touch the entry angle is ~0 and rounding (acos near 1) could put it just below 0, a full turn away.


def _rows(rows):
    return slice(None) if rows is None else rows


def done_levels(model, collided: np.ndarray, finger_q: np.ndarray, rows=None) -> np.ndarray:
    """Level-first ``(3, n, 5)`` bool: the flexion joint (level, finger) has finished closing — a
    phalanx of its subtree is in contact, or it is at its upper limit (the thumb's missing distal:
    True). ``collided``: ``(n, 16)``; ``finger_q``: ``(n, 19)``; ``rows``: their batch rows."""
    n = collided.shape[0]
    sub = np.zeros((3, n, 5), dtype=bool)
    four = collided[:, 3:15].reshape(n, 4, 3)  # index..pinky, levels
    sub[2, :, 1:] = four[:, :, 2]
    np.logical_or(four[:, :, 1], sub[2, :, 1:], out=sub[1, :, 1:])
    sub[1, :, 0] = collided[:, 2]
    np.logical_or(four[:, :, 0], sub[1, :, 1:], out=sub[0, :, 1:])
    np.logical_or(collided[:, 1], sub[1, :, 0], out=sub[0, :, 0])
    sub |= flexion_levels(finger_q) >= model.upper_lf[:, _rows(rows)] - _LIMIT_TOL
    return sub


def joints_done(model, collided: np.ndarray, finger_q: np.ndarray) -> np.ndarray:
    """``(B, 14)`` bool in kinematics.FLEXION_JOINTS order: see :func:`done_levels`."""
    d = done_levels(model, collided, finger_q).transpose(1, 2, 0).reshape(-1, 15)
    return np.concatenate([d[:, 0:2], d[:, 3:15]], axis=1)


def at_limit(model, finger_q: np.ndarray) -> np.ndarray:
    """``(B, 14)`` bool: flexion joint at (or beyond) its upper limit (kinematics.FLEXION_JOINTS order)."""
    return finger_q[:, _FLEX_COL_VALID] >= model.joint_max[:, _FLEX_COL_VALID] - _LIMIT_TOL


def close_fingers(
    model, finger_q: np.ndarray, done: np.ndarray, obj_local: np.ndarray, rows=None
) -> tuple[np.ndarray, np.ndarray]:
    """One closing step for n scenarios: new ``(n, 19)`` finger joints and the new hand particle
    positions in the palm frame, component-first ``(3, n, 15)``.

    ``finger_q``: ``(n, 19)``; ``done``: ``(3, n, 5)`` from :func:`done_levels` (those joints do not
    move); ``obj_local``: ``(3, n)`` the object centre in the palm frame (m); ``rows``: their batch rows.

    Each sweep is first tested cheaply: the minimum of d²(δ) over [0, Δ] is at an end or, when the
    derivative changes sign inside, A − √(B² + C²). Only spheres that can touch within the step get the
    exact entry angle (atan2, acos). Between levels the bone directions are turned by the chosen step
    (cos/sin of the step, not of every angle again).
    """
    sel = _rows(rows)
    n = finger_q.shape[0]
    delta = model.finger_step[sel][:, None]  # (n, 1) rad
    cos_d, sin_d = model.finger_step_cos[sel][:, None], model.finger_step_sin[sel][:, None]
    fx, fy, fz = frame_columns(model, abduction(finger_q), rows)  # (3, n, 5) each
    rel = obj_local[:, :, None] - model.base_c[:, sel]  # (3, n, 5)
    xo = (rel * fx).sum(axis=0)  # the object in each finger's frame: off-plane distance,
    ao = (rel * fy).sum(axis=0)  # and in-plane coordinates (n, 5)
    bo = (rel * fz).sum(axis=0)
    base_d2 = xo * xo
    d2, touch2 = model.reach2_lf[:, sel], model.touch2_lf[:, sel]
    length, ell, upper = model.length_lf[:, sel], model.ell_lf[:, sel], model.upper_lf[:, sel]
    flex = flexion_levels(finger_q)
    phi = np.cumsum(flex, axis=0)
    c, s = np.cos(phi), np.sin(phi)
    moving = ~done
    levels = moving.reshape(3, -1).any(axis=1).tolist()
    for k in range(3):
        if not levels[k]:
            continue
        ja, jb, pa, pb = planar_from(c, s, length, ell)
        va, vb = pa[k:] - ja[k], pb[k:] - jb[k]  # the subtree's spheres relative to joint k
        wa, wb = ja[k] - ao, jb[k] - bo  # joint k relative to the object (in-plane)
        a_ = (base_d2 + wa * wa + wb * wb) + (va * va + vb * vb)
        b_ = 2.0 * (wa * va + wb * vb)
        c_ = 2.0 * (wb * va - wa * vb)
        start = a_ + b_  # d²(0)
        end = a_ + b_ * cos_d + c_ * sin_d  # d²(Δ)
        low = np.minimum(start, end)
        dip = (c_ < 0.0) & (c_ * cos_d - b_ * sin_d > 0.0)  # derivative changes sign inside [0, Δ]
        amp = np.sqrt(b_ * b_ + c_ * c_)
        low = np.where(dip, a_ - amp, low)
        # touching already (within 1 µm) and turning inward (d(d²)/dδ = C < 0 at 0): blocked
        blocked = (start <= touch2[k:]) & (c_ < 0.0)
        hit = (low <= d2[k:]) & (start > touch2[k:])
        cand = np.where(blocked, 0.0, np.inf)
        if hit.any():
            i = np.nonzero(hit)
            kappa = (d2[k:][i] - a_[i]) / np.maximum(amp[i], 1e-300)
            cand[i] = np.mod(np.arctan2(c_[i], b_[i]) + np.arccos(np.clip(kappa, -1.0, 1.0)), _TWO_PI)
        allowed = cand.min(axis=0)  # (n, 5)
        step = np.minimum(np.minimum(delta, allowed), np.maximum(upper[k] - flex[k], 0.0))
        step *= moving[k]
        flex[k] += step
        cs, sn = np.cos(step), np.sin(step)  # turn the bone directions of levels k.. by the step
        c_k, s_k = c[k:] * cs - s[k:] * sn, s[k:] * cs + c[k:] * sn
        c[k:], s[k:] = c_k, s_k
    _, _, pa, pb = planar_from(c, s, length, ell)
    local = np.zeros((3, n, 15))
    base = model.base_c[:, sel]
    for i in range(3):
        local[i, :, 1:] = levels_to_hand(base[i] + pa * fy[i] + pb * fz[i])
    return with_flexion_levels(finger_q, flex), local


def open_fingers(model, finger_q: np.ndarray, rows=None) -> np.ndarray:
    """One opening step for n scenarios: every finger joint moves toward its rest value by at most
    finger_rate·dt. ``finger_q``: ``(n, 19)``."""
    sel = _rows(rows)
    delta = model.finger_step[sel][:, None]
    return finger_q + np.clip(model.joint_rest[sel] - finger_q, -delta, delta)
