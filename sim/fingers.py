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
    with_flexion_levels,
)
from .model import (
    LF_ABD,
    LF_BASE,
    LF_COS,
    LF_DELTA,
    LF_ELL,
    LF_FRAME,
    LF_LENGTH,
    LF_REACH2,
    LF_SIN,
    LF_TOUCH2,
    LF_UPPER,
)

_VALID = FLEXION_INDEX >= 0  # (5, 3) slots that are real phalanges / flexion joints
_FLEX_COL_VALID = FLEXION_INDEX[_VALID]  # (14,) columns of the 19 finger joints, slot order
_TWO_PI = 2.0 * np.pi
_PHALANX_SLOTS = np.flatnonzero(_VALID.reshape(-1))  # (14,) of the 15 (finger, level) slots, particle order
_DENSE_MAX = 16  # up to this many scenarios the entry angle is computed for every sphere (fewer calls)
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


def _planar(c: np.ndarray, s: np.ndarray, length: np.ndarray, ell: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`sim.kinematics.planar_from` in fewer calls: joints 1 and 2 ``(2, n, 5)`` (joint 0 is the
    origin) and the particles ``(3, n, 5)``, in-plane coordinates (a, b); the same sums, so the same bits."""
    ja = np.add.accumulate((length[:2] * c[:2]), axis=0)
    jb = np.add.accumulate((length[:2] * s[:2]), axis=0)
    pa, pb = ell * c, ell * s
    pa[1:] += ja
    pb[1:] += jb
    return ja, jb, pa, pb


def _entry_angle(d2, a_, b_, c_, amp) -> np.ndarray:
    """First δ in [0, 2π) with A + B·cos δ + C·sin δ = D² while entering:
    atan2(C, B) + acos((D² − A)/√(B² + C²))."""
    kappa = (d2 - a_) / np.maximum(amp, 1e-150)
    return np.mod(np.arctan2(c_, b_) + np.arccos(np.minimum(np.maximum(kappa, -1.0), 1.0)), _TWO_PI)


def close_fingers(
    model, finger_q: np.ndarray, done: np.ndarray, obj_local: np.ndarray, rows=None
) -> tuple[np.ndarray, np.ndarray]:
    """One closing step for n scenarios: new ``(n, 19)`` finger joints and the new hand particle
    positions in the palm frame, component-first ``(3, n, 15)``.

    ``finger_q``: ``(n, 19)``; ``done``: ``(3, n, 5)`` from :func:`done_levels` (those joints do not
    move); ``obj_local``: ``(3, n)`` the object centre in the palm frame (m); ``rows``: their batch rows.

    Each sweep is first tested cheaply: the minimum of d²(δ) over [0, Δ] is at an end or, when the
    derivative changes sign inside, A − √(B² + C²). Only spheres that can touch within the step get the
    exact entry angle (atan2, acos; for a small batch on every sphere, which costs fewer calls than
    selecting). Between levels the bone directions are turned by the chosen step (cos/sin of the step,
    not of every angle again). The per-finger geometry comes packed in ``model.finger_lf`` (one gather);
    the finger frames are the model's rest-abduction ones unless the abduction differs from rest.
    """
    n = finger_q.shape[0]
    geo = model.finger_lf if rows is None else model.finger_lf[:, rows]  # (FINGER_ROWS, n, 5)
    delta, cos_d, sin_d = geo[LF_DELTA], geo[LF_COS], geo[LF_SIN]  # (n, 5) rad
    abd = abduction(finger_q)
    if (abd == geo[LF_ABD]).all():
        frames = geo[LF_FRAME].reshape(3, 3, n, 5)  # [axis x/y/z, component, n, finger]
    else:
        frames = np.stack(frame_columns(model, abd, rows))
    base = geo[LF_BASE]
    rel = obj_local[:, :, None] - base  # (3, n, 5)
    xo, ao, bo = (rel * frames).sum(axis=1)  # the object in each finger's frame: off-plane, in-plane
    base_d2 = xo * xo
    d2, touch2 = geo[LF_REACH2], geo[LF_TOUCH2]
    length, ell, upper = geo[LF_LENGTH], geo[LF_ELL], geo[LF_UPPER]
    flex = flexion_levels(finger_q)
    phi = np.add.accumulate(flex, axis=0)
    c, s = np.cos(phi), np.sin(phi)
    moving = ~done
    levels = moving.reshape(3, -1).any(axis=1).tolist()
    # the most each joint may turn: the rate, its room to the limit; 0 where it does not move
    limit = np.minimum(delta, np.maximum(upper - flex, 0.0))
    limit *= moving
    dense = n <= _DENSE_MAX
    for k in range(3):
        if not levels[k]:
            continue
        ja, jb, pa, pb = _planar(c, s, length, ell)
        if k:
            va, vb = pa[k:] - ja[k - 1], pb[k:] - jb[k - 1]  # the subtree's spheres relative to joint k
            wa, wb = ja[k - 1] - ao, jb[k - 1] - bo  # joint k relative to the object (in-plane)
        else:  # joint 0 is the knuckle, the plane's origin
            va, vb = pa, pb
            wa, wb = 0.0 - ao, 0.0 - bo
        a_ = (base_d2 + wa * wa + wb * wb) + (va * va + vb * vb)
        b_ = 2.0 * (wa * va + wb * vb)
        c_ = 2.0 * (wb * va - wa * vb)
        start = a_ + b_  # d²(0)
        end = a_ + b_ * cos_d + c_ * sin_d  # d²(Δ)
        low = np.minimum(start, end)
        inward = c_ < 0.0
        dip = inward & (c_ * cos_d - b_ * sin_d > 0.0)  # derivative changes sign inside [0, Δ]
        amp = np.sqrt(b_ * b_ + c_ * c_)
        low = np.where(dip, a_ - amp, low)
        # touching already (within 1 µm) and turning inward (d(d²)/dδ = C < 0 at 0): blocked
        near = start <= touch2[k:]
        blocked = near & inward
        hit = (low <= d2[k:]) & ~near
        cand = np.where(blocked, 0.0, np.inf)
        if dense:
            cand = np.where(hit, _entry_angle(d2[k:], a_, b_, c_, amp), cand)
        elif hit.any():
            i = np.nonzero(hit)
            cand[i] = _entry_angle(d2[k:][i], a_[i], b_[i], c_[i], amp[i])
        step = np.minimum(np.minimum.reduce(cand, axis=0), limit[k])  # (n, 5)
        flex[k] += step
        cs, sn = np.cos(step), np.sin(step)  # turn the bone directions of levels k.. by the step
        c_k, s_k = c[k:] * cs - s[k:] * sn, s[k:] * cs + c[k:] * sn
        c[k:], s[k:] = c_k, s_k
    _, _, pa, pb = _planar(c, s, length, ell)
    fy, fz = frames[1], frames[2]
    # (3 components, 3 levels, n, 5) -> (3, n, 5 fingers, 3 levels) -> the 14 phalanges
    hand = base[:, None] + pa * fy[:, None] + pb * fz[:, None]
    local = np.zeros((3, n, 15))
    np.take(hand.transpose(0, 2, 3, 1).reshape(3, n, 15), _PHALANX_SLOTS, axis=2, out=local[:, :, 1:])
    return with_flexion_levels(finger_q, flex), local


def open_fingers(model, finger_q: np.ndarray, rows=None) -> np.ndarray:
    """One opening step for n scenarios: every finger joint moves toward its rest value by at most
    finger_rate·dt. ``finger_q``: ``(n, 19)``."""
    sel = _rows(rows)
    delta = model.finger_step[sel][:, None]
    return finger_q + np.clip(model.joint_rest[sel] - finger_q, -delta, delta)
