"""Forward kinematics of the hand chain (the paper's Algorithm 2) and the palm's Euler convention.

**Palm rotation.** ``R = Ry(palm_ry) · Rx(palm_rx) · Rz(palm_rz)``: intrinsic yaw about y, then pitch
about the new x, then roll about the new z. The palm's forward axis (palm-frame ``+z``) is then
``(sin ry · cos rx, −sin rx, cos ry · cos rx)``: positive ``palm_rx`` pitches it down, positive
``palm_ry`` turns it toward ``+x``, ``palm_rz`` rolls the hand about it. At ``palm_rx = ±90°`` (palm
facing straight down or up) yaw and roll are not separable (gimbal lock); :func:`matrix_to_euler`
then puts all of it in yaw.

**Chain.** The root is the palm (translation ``palm_t*``, rotation ``R``). Each finger's proximal joint
sits at its knuckle with frame ``F0 = R · base_rotation · Rz(proximal_y)`` (abduction about the palm
normal), then flexion ``Rx(proximal_x)``; the intermediate joint sits at the end of the proximal bone and
flexes by ``Rx(intermediate_x)``, the distal likewise. As in Algorithm 2 a proximal particle is
``T_palm · R · T_base · R_base · Rz(abd) · Rx(φ1) · e1``, an intermediate one
``… · Rx(φ1) · T(L1) · Rx(φ2) · e2`` and a distal one ``… · T(L2) · Rx(φ3) · e3``, with the end effector
``e_k`` at ``particle_at · L_k`` along the bone.

All flexions of one finger turn about the same axis (its frame's x), so a finger lies in the plane
spanned by ``F0``'s y and z columns through its knuckle, and its bone k points along
``cos Φk · y + sin Φk · z`` with the cumulative angle ``Φk = φ1 + … + φk``. The code uses this: a
finger's particles are ``knuckle + a · y + b · z`` with planar coordinates ``(a, b)``.
"""

from __future__ import annotations

import numpy as np

from .names import FINGER_JOINTS, FINGERS, JOINT_INDEX, PHALANGES, finger_joints

# For each finger, the index into FINGER_JOINTS of its abduction and of its three flexions (-1: none).
ABDUCTION_INDEX = np.array([FINGER_JOINTS.index(f"{f}_proximal_y") for f in FINGERS])
FLEXION_INDEX = np.array(
    [
        [FINGER_JOINTS.index(f"{f}_{p}_x") if f"{f}_{p}_x" in finger_joints(f) else -1 for p in PHALANGES]
        for f in FINGERS
    ]
)
# The 14 flexion joints in FINGER_JOINTS order, and their (finger, level) slot.
FLEXION_JOINTS: tuple[str, ...] = tuple(j for j in FINGER_JOINTS if not j.endswith("_proximal_y"))
FLEXION_SLOT = np.array([[f, k] for f in range(5) for k in range(3) if FLEXION_INDEX[f, k] >= 0])
# Offset of the finger joints inside the 25-entry q.
FINGER_Q0 = JOINT_INDEX[FINGER_JOINTS[0]]


def euler_to_matrix(angles: np.ndarray) -> np.ndarray:
    """Palm rotation from ``(..., 3)`` angles ``[rx, ry, rz]`` (rad): ``Ry·Rx·Rz``, shape ``(..., 3, 3)``."""
    angles = np.asarray(angles, dtype=float)
    cx, cy, cz = np.cos(angles[..., 0]), np.cos(angles[..., 1]), np.cos(angles[..., 2])
    sx, sy, sz = np.sin(angles[..., 0]), np.sin(angles[..., 1]), np.sin(angles[..., 2])
    out = np.empty((*angles.shape[:-1], 3, 3))
    out[..., 0, 0] = cy * cz + sy * sx * sz
    out[..., 0, 1] = -cy * sz + sy * sx * cz
    out[..., 0, 2] = sy * cx
    out[..., 1, 0] = cx * sz
    out[..., 1, 1] = cx * cz
    out[..., 1, 2] = -sx
    out[..., 2, 0] = -sy * cz + cy * sx * sz
    out[..., 2, 1] = sy * sz + cy * sx * cz
    out[..., 2, 2] = cy * cx
    return out


def matrix_to_euler(rot: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_to_matrix`: ``(..., 3, 3)`` -> ``(..., 3)`` ``[rx, ry, rz]`` with
    ``rx`` in [-π/2, π/2]. In gimbal lock (|rx| = π/2) roll is set to 0 and the rest goes to yaw."""
    rot = np.asarray(rot, dtype=float)
    out = np.empty((*rot.shape[:-2], 3))
    r02, r12, r22 = rot[..., 0, 2], rot[..., 1, 2], rot[..., 2, 2]
    out[..., 0] = np.arctan2(-r12, np.hypot(r02, r22))
    locked = np.hypot(r02, r22) < 1e-12
    out[..., 1] = np.where(locked, np.arctan2(-rot[..., 2, 0], rot[..., 0, 0]), np.arctan2(r02, r22))
    out[..., 2] = np.where(locked, 0.0, np.arctan2(rot[..., 1, 0], rot[..., 1, 1]))
    return out


def _slots_to_hand(x: np.ndarray) -> np.ndarray:
    """``(..., 5, 3)`` per (finger, phalanx) slot -> ``(..., 14)`` phalanges in names.HAND_PARTICLES
    order (drops the thumb's missing distal, slot 2)."""
    flat = x.reshape(*x.shape[:-2], 15)
    return np.concatenate([flat[..., 0:2], flat[..., 3:15]], axis=-1)


def levels_to_hand(x: np.ndarray) -> np.ndarray:
    """Level-first ``(3, n, 5)`` (phalanx level, scenario, finger) -> ``(n, 14)`` in HAND_PARTICLES order."""
    return _slots_to_hand(x.transpose(1, 2, 0))


def finger_frames(base_rotation: np.ndarray, abduction: np.ndarray) -> np.ndarray:
    """``base_rotation · Rz(abduction)``: the proximal joint frames before flexion, in the palm frame.

    ``base_rotation``: ``(B, 5, 3, 3)``; ``abduction``: ``(B, 5)`` rad. Returns ``(B, 5, 3, 3)`` whose
    columns are the finger's lateral (flexion) axis x, its open direction y and its closing direction z.
    """
    c, s = np.cos(abduction)[..., None], np.sin(abduction)[..., None]
    x, y = base_rotation[..., :, 0], base_rotation[..., :, 1]
    out = np.empty(np.broadcast_shapes(base_rotation.shape, (*abduction.shape, 3, 3)))
    out[..., :, 0] = c * x + s * y
    out[..., :, 1] = c * y - s * x
    out[..., :, 2] = base_rotation[..., :, 2]
    return out


def slot_flexion(finger_q: np.ndarray) -> np.ndarray:
    """``(B, 19)`` finger joints -> ``(B, 5, 3)`` flexion per (finger, phalanx) slot (0 where missing)."""
    return np.where(FLEXION_INDEX >= 0, finger_q[..., np.maximum(FLEXION_INDEX, 0)], 0.0)


# Layout of FINGER_JOINTS: thumb px, py, ix; then 4 × (px, py, ix, dx) for index..pinky.
assert FINGER_JOINTS[:3] == ("thumb_proximal_x", "thumb_proximal_y", "thumb_intermediate_x")
assert FINGER_JOINTS[3:7] == (
    "index_proximal_x",
    "index_proximal_y",
    "index_intermediate_x",
    "index_distal_x",
)


def flexion_levels(finger_q: np.ndarray) -> np.ndarray:
    """``(n, 19)`` -> level-first flexions ``(3, n, 5)`` (0 in the thumb's missing distal)."""
    n = finger_q.shape[0]
    four = finger_q[:, 3:].reshape(n, 4, 4)
    out = np.empty((3, n, 5))
    out[0, :, 0] = finger_q[:, 0]
    out[1, :, 0] = finger_q[:, 2]
    out[2, :, 0] = 0.0
    out[0, :, 1:] = four[:, :, 0]
    out[1, :, 1:] = four[:, :, 2]
    out[2, :, 1:] = four[:, :, 3]
    return out


def with_flexion_levels(finger_q: np.ndarray, flex: np.ndarray) -> np.ndarray:
    """A copy of ``finger_q`` ``(n, 19)`` with the flexions from level-first ``flex`` ``(3, n, 5)``."""
    n = finger_q.shape[0]
    out = finger_q.copy()
    four = out[:, 3:].reshape(n, 4, 4)
    out[:, 0] = flex[0, :, 0]
    out[:, 2] = flex[1, :, 0]
    four[:, :, 0] = flex[0, :, 1:]
    four[:, :, 2] = flex[1, :, 1:]
    four[:, :, 3] = flex[2, :, 1:]
    return out


def abduction(finger_q: np.ndarray) -> np.ndarray:
    """``(n, 19)`` -> ``(n, 5)`` abduction angles (proximal_y)."""
    out = np.empty((finger_q.shape[0], 5))
    out[:, 0] = finger_q[:, 1]
    out[:, 1:] = finger_q[:, 4::4]
    return out


def planar_from(c: np.ndarray, s: np.ndarray, length: np.ndarray, ell: np.ndarray) -> tuple[np.ndarray, ...]:
    """In-plane coordinates of the fingers' joints and particles, level-first.

    ``c``, ``s``: ``(3, n, 5)`` cos and sin of the cumulative flexion Φ (the bone directions
    ``u_k = (cos Φk, sin Φk)``); ``length``, ``ell``: ``(3, n, 5)`` bone lengths and particle offsets
    along the bones (particle_at · length). Returns ``(ja, jb, pa, pb)``, each ``(3, n, 5)``: joint k
    (the start of bone k) at ``Σ_{j<k} L_j u_j``, particle k at joint k + ``ell_k u_k``.
    """
    lc, ls = length * c, length * s
    ja, jb = np.zeros_like(c), np.zeros_like(s)
    ja[1], jb[1] = lc[0], ls[0]
    np.add(lc[0], lc[1], out=ja[2])
    np.add(ls[0], ls[1], out=jb[2])
    return ja, jb, ja + ell * c, jb + ell * s


def planar(flex: np.ndarray, length: np.ndarray, ell: np.ndarray) -> tuple[np.ndarray, ...]:
    """:func:`planar_from` for level-first flexion angles ``flex`` ``(3, n, 5)`` (rad)."""
    phi = np.cumsum(flex, axis=0)
    return planar_from(np.cos(phi), np.sin(phi), length, ell)


def frame_columns(model, abd: np.ndarray, rows=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The fingers' frame axes in the palm frame, component-first ``(3, n, 5)`` each: x (flexion axis),
    y (open direction), z (closing direction), for abduction angles ``abd`` ``(n, 5)``."""
    sel = slice(None) if rows is None else rows
    rot = model.base_rot_c[:, :, sel]  # (3 components, 3 columns, n, 5)
    c, s = np.cos(abd), np.sin(abd)
    x, y = rot[:, 0], rot[:, 1]
    return c * x + s * y, c * y - s * x, rot[:, 2]


def local_components(model, finger_q: np.ndarray, rows=None) -> np.ndarray:
    """Hand particle positions in the palm frame, component-first ``(3, n, 15)`` (m).

    ``finger_q``: ``(n, 19)``; ``rows``: indices of the model's batch these n rows belong to (None: all).
    Column 0 is the palm (the origin), then names.HAND_PARTICLES.
    """
    sel = slice(None) if rows is None else rows
    _, fy, fz = frame_columns(model, abduction(finger_q), rows)
    _, _, pa, pb = planar(flexion_levels(finger_q), model.length_lf[:, sel], model.ell_lf[:, sel])
    n = finger_q.shape[0]
    out = np.zeros((3, n, 15))
    base = model.base_c[:, sel]  # (3, n, 5)
    for i in range(3):
        out[i, :, 1:] = levels_to_hand(base[i] + pa * fy[i] + pb * fz[i])
    return out


def local_positions(model, finger_q: np.ndarray) -> np.ndarray:
    """Hand particle positions in the palm frame, ``(B, 15, 3)`` (m), for finger joints ``(B, 19)``.

    Row 0 is the palm (the origin); rows 1..14 follow ``names.HAND_PARTICLES``.
    """
    return local_components(model, np.asarray(finger_q, dtype=float)).transpose(1, 2, 0)


def world_components(palm: np.ndarray, rot_c: np.ndarray, local: np.ndarray) -> np.ndarray:
    """``palm + R · local`` component-first: ``palm`` ``(3, n)``, ``rot_c`` ``(3, 3, n)`` (``rot_c[i, j]``
    = R_ij), ``local`` ``(3, n, k)`` -> ``(3, n, k)``."""
    out = rot_c[:, 0, :, None] * local[0]
    out += rot_c[:, 1, :, None] * local[1]
    out += rot_c[:, 2, :, None] * local[2]
    out += palm[:, :, None]
    return out


def forward_kinematics(model, palm_pos: np.ndarray, palm_rot: np.ndarray, finger_q: np.ndarray) -> np.ndarray:
    """World positions of the 15 hand particles, ``(B, 15, 3)`` (m) — Algorithm 2.

    ``palm_pos``: ``(B, 3)`` m; ``palm_rot``: ``(B, 3, 3)`` (palm frame -> world, columns = palm axes);
    ``finger_q``: ``(B, 19)`` rad in ``names.FINGER_JOINTS`` order. ``model`` is a ``sim.model.Model``
    of the same batch size (its geometry).
    """
    local = local_positions(model, finger_q)
    return np.asarray(palm_pos, dtype=float)[:, None, :] + local @ np.swapaxes(palm_rot, -1, -2)


def forward_kinematics_q(model, q: np.ndarray) -> np.ndarray:
    """Like :func:`forward_kinematics` from the full ``(B, 25)`` joint vector (``names.JOINTS`` order:
    palm translation, palm Euler angles per :func:`euler_to_matrix`, finger joints)."""
    q = np.asarray(q, dtype=float)
    return forward_kinematics(model, q[:, 0:3], euler_to_matrix(q[:, 3:6]), q[:, FINGER_Q0:])
