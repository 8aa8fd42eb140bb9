"""Forward kinematics of the hand chain (the paper's Algorithm 2) and the palm's Euler convention.

**Palm rotation.** ``R = Ry(palm_ry) · Rx(palm_rx) · Rz(palm_rz)``: intrinsic yaw about y, then pitch
about the new x, then roll about the new z. The palm's forward axis (palm-frame ``+z``) is then
``(sin ry · cos rx, −sin rx, cos ry · cos rx)``: positive ``palm_rx`` pitches it down, positive
``palm_ry`` turns it toward ``+x``, ``palm_rz`` rolls the hand about it. At ``palm_rx = ±90°`` (palm
facing straight down or up) yaw and roll are not separable (gimbal lock); :func:`euler_of` then puts
all of it in yaw.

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

The scalar functions (one scenario; ``p`` is its ``Model.par`` record) are what the step runs;
:func:`forward_kinematics`, :func:`euler_to_matrix` and friends run them over a batch for Python
callers (the bridge's obstacle, the model's start check, tests).
"""

from __future__ import annotations

import math

import numpy as np

from .infra.jit import jit
from .names import FINGER_JOINTS, FINGERS, HAND_PARTICLES, JOINT_INDEX, PHALANGES, finger_joints

# For each finger, the index into FINGER_JOINTS of its abduction and of its three flexions (-1: none).
ABDUCTION_INDEX = np.array([FINGER_JOINTS.index(f"{f}_proximal_y") for f in FINGERS])
FLEXION_INDEX = np.array(
    [
        [FINGER_JOINTS.index(f"{f}_{p}_x") if f"{f}_{p}_x" in finger_joints(f) else -1 for p in PHALANGES]
        for f in FINGERS
    ]
)
# The hand particle of each (finger, phalanx) slot (-1 for the thumb's missing distal).
SLOT_PARTICLE = np.array(
    [
        [HAND_PARTICLES.index(f"{f}_{p}") if f"{f}_{p}" in HAND_PARTICLES else -1 for p in PHALANGES]
        for f in FINGERS
    ]
)
assert ((SLOT_PARTICLE < 0) == (FLEXION_INDEX < 0)).all()
# The 14 flexion joints in FINGER_JOINTS order, their (finger, level) slot and index into the 19.
FLEXION_JOINTS: tuple[str, ...] = tuple(j for j in FINGER_JOINTS if not j.endswith("_proximal_y"))
FLEXION_SLOT = np.array([[f, k] for f in range(5) for k in range(3) if FLEXION_INDEX[f, k] >= 0])
FLEXION_COLUMN = np.array([FINGER_JOINTS.index(j) for j in FLEXION_JOINTS])
# Offset of the finger joints inside the 25-entry q.
FINGER_Q0 = JOINT_INDEX[FINGER_JOINTS[0]]
N_HAND = len(HAND_PARTICLES)
# Rows of the finger chain's scratch (CHAIN_ROWS, 3): frame axes x, y, z (3 rows), then one row each.
CHAIN_FRAME, CHAIN_C, CHAIN_S, CHAIN_FLEX, CHAIN_CAND, CHAIN_JA, CHAIN_JB, CHAIN_PA, CHAIN_PB = (
    0, 3, 4, 5, 6, 7, 8, 9, 10,
)  # fmt: skip
CHAIN_ROWS = 11


@jit
def euler_into(rx, ry, rz, r):
    """``Ry(ry) · Rx(rx) · Rz(rz)`` into ``r`` (3, 3)."""
    cx, cy, cz = math.cos(rx), math.cos(ry), math.cos(rz)
    sx, sy, sz = math.sin(rx), math.sin(ry), math.sin(rz)
    r[0, 0] = cy * cz + sy * sx * sz
    r[0, 1] = -cy * sz + sy * sx * cz
    r[0, 2] = sy * cx
    r[1, 0] = cx * sz
    r[1, 1] = cx * cz
    r[1, 2] = -sx
    r[2, 0] = -sy * cz + cy * sx * sz
    r[2, 1] = sy * sz + cy * sx * cz
    r[2, 2] = cy * cx


@jit
def euler_of(r, out):
    """The inverse of :func:`euler_into`: ``[rx, ry, rz]`` of ``r`` into ``out`` (3,), ``rx`` in
    [-π/2, π/2]; in gimbal lock roll is 0 and the rest goes to yaw."""
    r02, r12, r22 = r[0, 2], r[1, 2], r[2, 2]
    h = math.hypot(r02, r22)
    out[0] = math.atan2(-r12, h)
    if h < 1e-12:
        out[1] = math.atan2(-r[2, 0], r[0, 0])
        out[2] = 0.0
    else:
        out[1] = math.atan2(r02, r22)
        out[2] = math.atan2(r[1, 0], r[1, 1])


@jit
def finger_frame(p, abd, f, frame):
    """``base_rotation · Rz(abd)`` of finger ``f``: its axes x (flexion), y (open direction), z (closing
    direction) in the palm frame, into ``frame[axis, component]``."""
    c, s = math.cos(abd), math.sin(abd)
    for i in range(3):
        x, y = p.base_rotation[f, i, 0], p.base_rotation[f, i, 1]
        frame[0, i] = c * x + s * y
        frame[1, i] = c * y - s * x
        frame[2, i] = p.base_rotation[f, i, 2]


@jit
def bone_directions(fq, f, c, s):
    """(cos Φk, sin Φk) of finger ``f``'s cumulative flexions from the 19 finger joints ``fq``."""
    phi = 0.0
    for k in range(3):
        j = FLEXION_INDEX[f, k]
        phi += 0.0 if j < 0 else fq[j]
        c[k], s[k] = math.cos(phi), math.sin(phi)


@jit
def planar_chain(p, f, c, s, ja, jb, pa, pb):
    """In-plane coordinates of finger ``f``: joint k (the start of bone k; joint 0 is the knuckle, the
    plane's origin) at ``Σ_{j<k} L_j u_j`` into (ja[k], jb[k]), particle k at joint k + ``ell_k u_k``
    into (pa[k], pb[k]), from the bone directions u_k = (c[k], s[k])."""
    ja[0], jb[0] = 0.0, 0.0
    ja[1] = p.length[f, 0] * c[0]
    jb[1] = p.length[f, 0] * s[0]
    ja[2] = ja[1] + p.length[f, 1] * c[1]
    jb[2] = jb[1] + p.length[f, 1] * s[1]
    for k in range(3):
        pa[k] = ja[k] + p.ell[f, k] * c[k]
        pb[k] = jb[k] + p.ell[f, k] * s[k]


@jit
def place_finger(p, f, chain, local):
    """Finger ``f``'s particles in the palm frame, ``knuckle + a·y + b·z``, into ``local`` (15, 3), from
    the frame and bone directions in ``chain`` (its CHAIN_* rows)."""
    frame = chain[CHAIN_FRAME : CHAIN_FRAME + 3]
    ja, jb, pa, pb = chain[CHAIN_JA], chain[CHAIN_JB], chain[CHAIN_PA], chain[CHAIN_PB]
    planar_chain(p, f, chain[CHAIN_C], chain[CHAIN_S], ja, jb, pa, pb)
    for k in range(3):
        i = SLOT_PARTICLE[f, k]
        if i >= 0:
            for d in range(3):
                local[i, d] = p.knuckle[f, d] + pa[k] * frame[1, d] + pb[k] * frame[2, d]


@jit
def finger_local(p, fq, local, chain):
    """Hand particles in the palm frame ``local`` (15, 3) for the 19 finger joints ``fq``; row 0 is
    the palm (the origin)."""
    for d in range(3):
        local[0, d] = 0.0
    for f in range(5):
        finger_frame(p, fq[ABDUCTION_INDEX[f]], f, chain[CHAIN_FRAME : CHAIN_FRAME + 3])
        bone_directions(fq, f, chain[CHAIN_C], chain[CHAIN_S])
        place_finger(p, f, chain, local)


@jit
def to_world(palm, r, local, out):
    """``palm + R · local`` for the 15 hand particles: ``out`` (≥ 15, 3)."""
    for i in range(N_HAND):
        for d in range(3):
            out[i, d] = r[d, 0] * local[i, 0] + r[d, 1] * local[i, 1] + r[d, 2] * local[i, 2] + palm[d]


# ---------------------------------------------------------------------------------------------------
# Batch entry points for Python callers.


@jit
def _euler_batch(angles, out):
    for b in range(angles.shape[0]):
        euler_into(angles[b, 0], angles[b, 1], angles[b, 2], out[b])


@jit
def _euler_of_batch(rot, out):
    for b in range(rot.shape[0]):
        euler_of(rot[b], out[b])


@jit
def _fk_batch(par, palm, rot, fq, out, local, chain):
    for b in range(palm.shape[0]):
        finger_local(par[b], fq[b], local[b], chain)
        to_world(palm[b], rot[b], local[b], out[b])


def euler_to_matrix(angles) -> np.ndarray:
    """Palm rotation from ``(..., 3)`` angles ``[rx, ry, rz]`` (rad): ``Ry·Rx·Rz``, shape ``(..., 3, 3)``."""
    a = np.ascontiguousarray(angles, dtype=float)
    flat = a.reshape(-1, 3)
    out = np.empty((flat.shape[0], 3, 3))
    _euler_batch(flat, out)
    return out.reshape(*a.shape[:-1], 3, 3)


def matrix_to_euler(rot) -> np.ndarray:
    """Inverse of :func:`euler_to_matrix`: ``(..., 3, 3)`` -> ``(..., 3)`` (see :func:`euler_of`)."""
    r = np.ascontiguousarray(rot, dtype=float)
    flat = r.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 3))
    _euler_of_batch(flat, out)
    return out.reshape(*r.shape[:-2], 3)


def _fk(par, palm_pos, palm_rot, finger_q) -> tuple[np.ndarray, np.ndarray]:
    # writable C copies: the step's own argument types, so no second compile of the chain for them
    batch = par.shape[0]
    palm = np.array(np.broadcast_to(palm_pos, (batch, 3)), dtype=float, order="C")
    rot = np.array(np.broadcast_to(palm_rot, (batch, 3, 3)), dtype=float, order="C")
    fq = np.array(finger_q, dtype=float, order="C")
    out, local = np.empty((batch, N_HAND, 3)), np.empty((batch, N_HAND, 3))
    _fk_batch(par, palm, rot, fq, out, local, np.empty((CHAIN_ROWS, 3)))
    return out, local


def forward_kinematics(model, palm_pos, palm_rot, finger_q) -> np.ndarray:
    """World positions of the 15 hand particles, ``(B, 15, 3)`` (m) — Algorithm 2.

    ``palm_pos``: ``(B, 3)`` m; ``palm_rot``: ``(B, 3, 3)`` (palm frame -> world, columns = palm axes);
    ``finger_q``: ``(B, 19)`` rad in ``names.FINGER_JOINTS`` order; ``model``: a ``sim.model.Model`` of
    the same batch size (its geometry).
    """
    return _fk(model.par, palm_pos, palm_rot, finger_q)[0]


def forward_kinematics_q(model, q) -> np.ndarray:
    """Like :func:`forward_kinematics` from the full ``(B, 25)`` joint vector (``names.JOINTS`` order:
    palm translation, palm Euler angles per :func:`euler_to_matrix`, finger joints)."""
    q = np.asarray(q, dtype=float)
    return forward_kinematics(model, q[:, 0:3], euler_to_matrix(q[:, 3:6]), q[:, FINGER_Q0:])


def local_positions(model, finger_q) -> np.ndarray:
    """Hand particles in the palm frame, ``(B, 15, 3)`` (m); row 0 is the palm (the origin)."""
    return local_positions_of(model.par, finger_q)


def local_positions_of(par, finger_q) -> np.ndarray:
    """:func:`local_positions` from ``Model.par`` records ``(B,)`` (one per row of ``finger_q``)."""
    return _fk(par, np.zeros(3), np.eye(3), finger_q)[1]
