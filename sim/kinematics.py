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


def planar_matrix(length: np.ndarray, particle_at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Matrices turning a finger's bone directions into particle and joint planar coordinates.

    ``length``, ``particle_at``: ``(..., 5, 3)``. Returns ``(M_particle, M_joint)``, each
    ``(..., 5, 3, 3)``, such that for bone directions ``c = cos Φ``, ``s = sin Φ`` (``(..., 5, 3)``) the
    particle coordinates are ``a = M_particle @ c``, ``b = M_particle @ s`` and the joint positions
    (bone starts) ``M_joint @ c``, ``M_joint @ s``: particle k is at ``Σ_{j<k} L_j u_j + at_k L_k u_k``.
    """
    length = np.asarray(length, dtype=float)
    lower = np.tril(np.ones((3, 3)), -1)  # j < k
    m_joint = lower * length[..., None, :]
    m_particle = m_joint + np.eye(3) * (particle_at * length)[..., None, :]
    return m_particle, m_joint


def finger_frames(base_rotation: np.ndarray, abduction: np.ndarray) -> np.ndarray:
    """``base_rotation · Rz(abduction)``: the proximal joint frames before flexion, in the palm frame.

    ``base_rotation``: ``(B, 5, 3, 3)`` (or ``(5, 3, 3)``); ``abduction``: ``(B, 5)`` rad.
    Returns ``(B, 5, 3, 3)`` whose columns are the finger's lateral (flexion) axis x, its open direction
    y and its closing direction z.
    """
    c, s = np.cos(abduction)[..., None], np.sin(abduction)[..., None]
    x, y = base_rotation[..., :, 0], base_rotation[..., :, 1]
    out = np.empty(np.broadcast_shapes(base_rotation.shape, (*abduction.shape, 3, 3)))
    out[..., :, 0] = c * x + s * y
    out[..., :, 1] = c * y - s * x
    out[..., :, 2] = base_rotation[..., :, 2]
    return out


def cumulative_flexion(finger_q: np.ndarray) -> np.ndarray:
    """``(B, 19)`` finger joints -> ``(B, 5, 3)`` cumulative flexion angles Φ (0 in the missing slot)."""
    finger_q = np.asarray(finger_q, dtype=float)
    flex = np.where(FLEXION_INDEX >= 0, finger_q[..., np.maximum(FLEXION_INDEX, 0)], 0.0)
    return np.cumsum(flex, axis=-1)


def local_positions(model, finger_q: np.ndarray) -> np.ndarray:
    """Hand particle positions in the palm frame, ``(B, 15, 3)`` (m), for finger joints ``(B, 19)``.

    Row 0 is the palm (the origin); rows 1..14 follow ``names.HAND_PARTICLES``.
    """
    finger_q = np.asarray(finger_q, dtype=float)
    frames = finger_frames(model.base_rotation, finger_q[..., ABDUCTION_INDEX])
    phi = cumulative_flexion(finger_q)
    a = (model.planar_particle @ np.cos(phi)[..., None])[..., 0]
    b = (model.planar_particle @ np.sin(phi)[..., None])[..., 0]
    pos = (
        model.base[..., None, :]
        + a[..., None] * frames[..., None, :, 1]
        + b[..., None] * frames[..., None, :, 2]
    )
    out = np.zeros((pos.shape[0], 15, 3))
    out[:, 1:] = pos.reshape(pos.shape[0], 15, 3)[:, model.slot_valid]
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
