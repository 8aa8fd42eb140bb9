"""Turning the palm toward the object while approaching (kinematic; every step, as the object can move).

``rotation: aim`` (default) — shortest arc at a bounded rate, then a rate-limited roll fix:

1. With f the palm's forward axis (palm-frame +z in world) and d = normalize(object − palm), the
   rotation axis is n = f × d / |f × d| and the remaining angle θ = atan2(|f × d|, f · d). Each step
   turns by ``min(θ, aim_rate·dt)`` about n (the same as ``min(1, aim_rate·dt/θ)`` of the arc); within
   one step of the target it lands exactly on it, so it does not chatter. If |object − palm| ≈ 0 there
   is nothing to aim at and the palm is left alone.
2. Antiparallel (θ ≈ π, |f × d| < 1e-9): the axis is the palm's own +y (the finger direction), a fixed,
   predictable choice — after the first step f × d is well defined and the turn continues about the
   same axis.
3. Roll about the new forward axis is then brought, at the same bounded rate, to put the palm's +y
   (fingers) toward the projection of world +y onto the plane ⟂ f: fingers on top, the thumb opposing
   them from below. Skipped when f is within 1e-6 of ±world y (no "up" in that plane).

``rotation: paper`` — the paper's Algorithm 4 as written: θ is the angle between the hand's *starting*
forward vector and object − palm; each step the X Euler angle (``palm_rx``) moves by one step of
``aim_rate·dt`` (1° at the defaults) toward the object's height while ``|palm_rx| < θ``, and the Y angle
(``palm_ry``) likewise toward the object's x while ``|palm_ry| < θ`` (the last step lands on θ). Signs
are the paper's table written for this project's forward axis +z (the paper's OpenGL forward is −z):
object below the palm -> ``palm_rx`` increases (pitch down); object at larger x -> ``palm_ry``
increases. Where the object is level with the palm (or straight ahead in x), that angle does not move
(the paper's table has ``<=`` for Y; read literally it would turn a pure-X target in Y too). A target
that needs only X or only Y ends exactly on it; one that needs both ends with both angles at θ, which
points the palm past the object — the failure the paper reports.
"""

from __future__ import annotations

import numpy as np

from .kinematics import euler_to_matrix

_ANTIPARALLEL = 1e-9
_NO_UP = 1e-6
_NO_TARGET = 1e-9
_NEGLIGIBLE = 1e-12  # rad: a turn this small is skipped (the frame is left exactly as it is)
_LEVEL = 1e-9  # m: the object counts as level with the palm in y (or x) for Algorithm 4

# Vectors are component-first, (3, n): rows x, y, z. A rotation is (3, 3, n): [i, j] = R_ij.


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over axis 0 of component-first arrays (broadcasting the rest)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


def rotate_about(rot: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """``Rodrigues(axis, angle) @ R``: turn the frames ``rot`` (3, 3, n) about unit ``axis`` (3, n)
    (world) by ``angle`` (n,) rad, right-handed."""
    c, s = np.cos(angle), np.sin(angle)
    k = axis[:, None, :]  # (3, 1, n): broadcast over the columns of R
    k_dot = (k * rot).sum(axis=0)  # (3 columns, n): k · column
    return c * rot + s * _cross(k, rot) + (1.0 - c) * k * k_dot


def aim_error(rot: np.ndarray, palm: np.ndarray, obj: np.ndarray) -> np.ndarray:
    """``(B,)`` rad: angle between the palm's forward axis and the direction to the object.
    ``rot``: ``(B, 3, 3)``; ``palm``, ``obj``: ``(B, 3)`` (the State's layout)."""
    f = rot[:, :, 2].T
    d = (obj - palm).T
    cross = _cross(f, d)
    return np.arctan2(np.sqrt((cross * cross).sum(axis=0)), (f * d).sum(axis=0))


def aim_step(
    rot: np.ndarray, palm: np.ndarray, obj: np.ndarray, max_angle: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One ``rotation: aim`` update, component-first: ``(new rotation (3, 3, n), changed (n,) bool)``.

    ``rot``: ``(3, 3, n)``; ``palm``, ``obj``: ``(3, n)`` m; ``max_angle``: ``(n,)`` rad this step
    (aim_rate·dt; 0 leaves a scenario's palm alone).
    """
    f = rot[:, 2]
    d = obj - palm
    dist = np.sqrt((d * d).sum(axis=0))
    d = d / np.maximum(dist, _NO_TARGET)
    cross = _cross(f, d)
    sin_t = np.sqrt((cross * cross).sum(axis=0))
    cos_t = (f * d).sum(axis=0)
    flip = sin_t < _ANTIPARALLEL
    axis = np.where(flip, rot[:, 1], cross / np.where(flip, 1.0, sin_t))
    turn = np.minimum(np.arctan2(sin_t, cos_t), max_angle)
    turn = np.where((dist > _NO_TARGET) & (turn > _NEGLIGIBLE) & ~(flip & (cos_t > 0.0)), turn, 0.0)
    turned = turn > 0.0
    if turned.any():
        rot = rotate_about(rot, axis, turn)
        f = rot[:, 2]
    # roll: the palm's +y toward world up, projected onto the plane ⟂ forward
    proj = -f[1] * f
    proj[1] += 1.0
    y = rot[:, 1]
    beta = np.arctan2((_cross(y, proj) * f).sum(axis=0), (y * proj).sum(axis=0))
    roll = np.clip(beta, -max_angle, max_angle)
    roll = np.where((np.sqrt((proj * proj).sum(axis=0)) > _NO_UP) & (np.abs(roll) > _NEGLIGIBLE), roll, 0.0)
    rolled = roll != 0.0
    if rolled.any():
        rot = rotate_about(rot, f, roll)
    return rot, turned | rolled


def paper_step(
    euler: np.ndarray,
    start_forward: np.ndarray,
    palm: np.ndarray,
    obj: np.ndarray,
    step_angle: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """One ``rotation: paper`` (Algorithm 4) update: new Euler angles ``(n, 3)`` and rotation
    ``(3, 3, n)``.

    ``euler``: ``(n, 3)`` [palm_rx, palm_ry, palm_rz] rad; ``start_forward``: ``(3, n)`` the hand's
    forward vector at t = 0; ``palm``, ``obj``: ``(3, n)``; ``step_angle``: ``(n,)`` rad (0: no change).
    """
    b = obj - palm
    cross = _cross(start_forward, b)
    theta = np.arctan2(np.sqrt((cross * cross).sum(axis=0)), (start_forward * b).sum(axis=0))
    toward = np.stack([-b[1], b[0]], axis=-1)  # below -> +rx; larger x -> +ry
    sign = np.where(np.abs(toward) < _LEVEL, 0.0, np.sign(toward))
    left = np.maximum(theta[:, None] - np.abs(euler[:, :2]), 0.0)
    out = euler.copy()
    out[:, :2] += sign * np.minimum(step_angle[:, None], left)
    return out, euler_to_matrix(out).transpose(1, 2, 0)
