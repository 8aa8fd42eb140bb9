"""The compiled step: the same physics as :mod:`sim.step`, one scenario at a time, compiled by numba.

``sim.step.step_numpy`` is the reference: vectorised over the batch, readable next to the paper, and
the one the unit tests of ``sim.aim``, ``sim.fingers``, ``sim.forces`` and ``sim.contact`` check by
hand. At one scenario it is bounded by numpy's per-call cost (a step is 60–250 array operations of
about a microsecond each), so this module writes the step out once more as scalar code over one
scenario — the same formulas, in the same order of operations, phase by phase — and numba compiles it
(``cache=True``: once per machine, about 10 s, then loaded from ``__pycache__``). The loop over the
batch's scenarios is compiled code, not Python. ``tests/sim/test_sim_kernel.py`` checks that both
agree on every field of every step of every shipped scenario, so the two cannot drift apart.

``step(model, state)`` takes and returns the :class:`sim.state.State` of :mod:`sim.step`; nothing else
changes for a caller. Which of the two ``sim.step.step`` runs is chosen by :mod:`sim.backend`
(``GRASPBRIDGE_SIM_BACKEND``).

Each section below names the function of the reference it mirrors; read that one's docstring for the
physics. Layouts: the State's component-first buffers, ``pos`` ``(3, B, 16)``, ``rot`` ``(3, 3, B)``,
``local`` ``(3, B, 15)``; finger slots are (finger, level) with level 0 proximal, 1 intermediate,
2 distal (the thumb's distal slot is empty).
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from . import aim, fingers, forces
from .kinematics import ABDUCTION_INDEX, FINGER_Q0, FLEXION_INDEX
from .model import (
    FINGER_ROWS,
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
    Model,
)
from .names import FINGERS, HAND_PARTICLES, OBJECT_INDEX, PHALANGES
from .state import APPROACH, CARRY, CLOSE, LIFT, RELEASE, State, assemble

try:
    import numba
except ImportError:  # pragma: no cover - numba is a declared dependency; sim.backend falls back to numpy
    numba = None


def _jit(fn):
    """Compile ``fn`` with numba, cached beside the source (or in numba's user-wide cache). Where no
    cache location is writable (a read-only install without a home directory) numba refuses caching
    at this point; the kernel then compiles in every process instead of failing to import. Without
    numba the functions stay plain Python (step() refuses to run them: far too slow), which also lets
    a debugger step through them."""
    if numba is None:
        return fn
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(nogil=True)(fn)


# Columns of the per-scenario parameter table (Model fields, one row per scenario; see _params).
_PARAM_COLUMNS = (
    "dt", "inv_dt", "palm_mass", "object_mass", "total_mass", "object_radius", "approach_speed",
    "carry_speed", "aim_step", "lift_force", "lift_height", "release_at", "rotation_paper",
    "ground_paper", "spring_k", "spring_damping", "ground_friction", "has_carry", "weight_y",
    "speed_bound", "eps_max", "dt_palm_mass", "dt_object_mass",
    "carry_to_x", "carry_to_y", "carry_to_z", "start_forward_x", "start_forward_y", "start_forward_z",
)  # fmt: skip
(
    P_DT, P_INV_DT, P_MH, P_MO, P_MT, P_RO, P_APPROACH_SPEED, P_CARRY_SPEED, P_AIM_STEP, P_LIFT_FORCE,
    P_LIFT_HEIGHT, P_RELEASE_AT, P_ROT_PAPER, P_GROUND_PAPER, P_K, P_DAMPING, P_FRICTION, P_HAS_CARRY,
    P_WEIGHT_Y, P_SPEED_BOUND, P_EPS_MAX, P_DT_MH, P_DT_MO, P_CARRY_TO, _, _, P_START_FWD, _, _,
) = range(len(_PARAM_COLUMNS))  # fmt: skip
N_PARAMS = len(_PARAM_COLUMNS)

# Row offsets into the packed finger table Model.finger_lf (plain ints for the compiled code).
LF_BASE0, LF_FRAME0, LF_REACH20, LF_TOUCH20 = LF_BASE.start, LF_FRAME.start, LF_REACH2.start, LF_TOUCH2.start
LF_LENGTH0, LF_ELL0, LF_UPPER0 = LF_LENGTH.start, LF_ELL.start, LF_UPPER.start

N_HAND = OBJECT_INDEX
WORK_ROWS = 11  # the finger chain's scratch rows: frame (3), c, s, flex, cand, ja, jb, pa, pb
_TWO_PI = 2.0 * math.pi
# The reference's tolerances (one definition each; numba reads module globals as constants).
_LIMIT_TOL = fingers._LIMIT_TOL
_CARRY_TAU = forces.CARRY_TIME_CONSTANT
_ANTIPARALLEL, _NO_UP, _NO_TARGET, _NEGLIGIBLE, _LEVEL = (
    aim._ANTIPARALLEL,
    aim._NO_UP,
    aim._NO_TARGET,
    aim._NEGLIGIBLE,
    aim._LEVEL,
)


def available() -> bool:
    """True when numba can be imported (the compiled step can run)."""
    return numba is not None


def needs_compile() -> bool:
    """True when this process's first compiled step will compile the kernel: numba's cache (in
    ``sim/__pycache__``, or its user-wide cache where that is not writable) has no entry for this
    source. A caller can say so before the pause (about 10 s on one core)."""
    if numba is None or _step_batch.signatures:
        return False
    try:  # numba's own index: empty when missing or written for another version of this file
        return not _step_batch._cache._cache_file._load_index()
    except Exception:  # pragma: no cover - numba internals changed; then just don't announce
        return False


# Lookup tables the compiled code indexes, per (finger, level): the hand particle (-1 for the thumb's
# missing distal), the index into the 19 finger joints of the flexion (-1 likewise); per finger: the
# abduction's index.
SLOT_PARTICLE = np.array(
    [
        [HAND_PARTICLES.index(f"{f}_{p}") if f"{f}_{p}" in HAND_PARTICLES else -1 for p in PHALANGES]
        for f in FINGERS
    ]
)
FLEX_INDEX = FLEXION_INDEX
ABD_INDEX = ABDUCTION_INDEX
assert ((SLOT_PARTICLE < 0) == (FLEX_INDEX < 0)).all()


def _params(model: Model) -> np.ndarray:
    par = np.zeros((model.batch, N_PARAMS))
    cols = {
        P_DT: model.dt,
        P_INV_DT: model.inv_dt,
        P_MH: model.palm_mass,
        P_MO: model.object_mass,
        P_MT: model.total_mass,
        P_RO: model.object_radius,
        P_APPROACH_SPEED: model.approach_speed,
        P_CARRY_SPEED: model.carry_speed,
        P_AIM_STEP: model.aim_step,
        P_LIFT_FORCE: model.lift_force,
        P_LIFT_HEIGHT: model.lift_height,
        P_RELEASE_AT: model.release_at,
        P_ROT_PAPER: model.rotation_paper,
        P_GROUND_PAPER: model.ground_paper,
        P_K: model.spring_k,
        P_DAMPING: model.spring_damping,
        P_FRICTION: model.ground_friction,
        P_HAS_CARRY: model.has_carry,
        P_WEIGHT_Y: model.weight_c[1],
        P_SPEED_BOUND: model.speed_bound,
        P_EPS_MAX: model.eps_max,
        P_DT_MH: model.dt_palm_mass,
        P_DT_MO: model.dt_object_mass,
    }
    for col, values in cols.items():
        par[:, col] = values
    par[:, P_CARRY_TO : P_CARRY_TO + 3] = model.carry_to
    par[:, P_START_FWD : P_START_FWD + 3] = model.start_forward
    return par


class _Packed:
    """The model's arrays in the kernel's layout (built once per Model)."""

    def __init__(self, model: Model):
        self.par = _params(model)
        self.reach = np.ascontiguousarray(model.reach)
        self.eps = np.ascontiguousarray(model.eps)
        self.finger = np.ascontiguousarray(model.finger_lf.transpose(1, 0, 2))  # (B, FINGER_ROWS, 5)
        self.base_rot = np.ascontiguousarray(model.base_rot_c.transpose(2, 0, 1, 3))  # (B, 3, 3, 5)
        self.rest = np.ascontiguousarray(model.joint_rest)
        assert self.finger.shape[1] == FINGER_ROWS


_PACKED: weakref.WeakKeyDictionary[Model, _Packed] = weakref.WeakKeyDictionary()


def _packed(model: Model) -> _Packed:
    packed = _PACKED.get(model)
    if packed is None:
        packed = _PACKED[model] = _Packed(model)
    return packed


def step(model: Model, state: State) -> State:
    """Advance every scenario by its dt (the compiled twin of ``sim.step.step_numpy``). Pure."""
    if numba is None:
        raise RuntimeError(
            "the compiled step needs numba (pip install numba), or GRASPBRIDGE_SIM_BACKEND=numpy"
        )
    p = _packed(model)
    f64, nb = np.float64, model.batch
    # The new state's arrays, allocated here and filled by the kernel: a compiled function that
    # returned them would box each one through a Python callback, where a signal handler that raises
    # (bridge.guard's StopRequested) would surface as a SystemError instead of its own exception.
    t, lift_start = np.empty((2, nb))
    phase = np.empty(nb, dtype=np.int8)
    pos, vel, force, stored = np.empty((4, 3, nb, N_HAND + 1))
    collided = np.empty((nb, N_HAND + 1), dtype=np.bool_)
    inst, ground_on = np.empty((2, nb), dtype=np.bool_)
    gap = np.empty((nb, N_HAND))
    q = np.empty((nb, state.q.shape[1]))
    rot = np.empty((3, 3, nb))
    local = np.empty((3, nb, N_HAND))
    target = np.empty((nb, 3))
    _step_batch(
        p.par,
        p.reach,
        p.eps,
        p.finger,
        p.base_rot,
        p.rest,
        np.ascontiguousarray(state.t, dtype=f64),
        np.ascontiguousarray(state.phase, dtype=np.int8),
        np.ascontiguousarray(state.pos.transpose(2, 0, 1), dtype=f64),
        np.ascontiguousarray(state.vel.transpose(2, 0, 1), dtype=f64),
        np.ascontiguousarray(state.collided, dtype=np.bool_),
        np.ascontiguousarray(state.gap, dtype=f64),
        np.ascontiguousarray(state.q, dtype=f64),
        np.ascontiguousarray(state.rot.transpose(1, 2, 0), dtype=f64),
        np.ascontiguousarray(state.local.transpose(2, 0, 1), dtype=f64),
        np.ascontiguousarray(state.inst, dtype=np.bool_),
        np.ascontiguousarray(state.ground_on, dtype=np.bool_),
        np.ascontiguousarray(state.lift_start, dtype=f64),
        np.ascontiguousarray(state.arm_target, dtype=f64),
        t,
        phase,
        pos,
        vel,
        force,
        stored,
        collided,
        gap,
        q,
        rot,
        local,
        inst,
        ground_on,
        lift_start,
        target,
    )
    return assemble(
        t=t,
        phase=phase,
        pos=pos.transpose(1, 2, 0),
        vel=vel.transpose(1, 2, 0),
        force=force.transpose(1, 2, 0),
        stored_force=stored.transpose(1, 2, 0),
        collided=collided,
        gap=gap,
        q=q,
        rot=rot.transpose(2, 0, 1),
        local=local.transpose(1, 2, 0),
        inst=inst,
        ground_on=ground_on,
        lift_start=lift_start,
        arm_target=target,
    )


# ---------------------------------------------------------------------------------------------------
# The compiled code: scalar functions over one scenario b.


@_jit
def _norm3(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@_jit
def _rotate_about(r, b, k0, k1, k2, angle):
    """sim.aim.rotate_about on the frame r[:, :, b] in place."""
    c, s = math.cos(angle), math.sin(angle)
    omc = 1.0 - c
    for j in range(3):
        r0, r1, r2 = r[0, j, b], r[1, j, b], r[2, j, b]
        kd = k0 * r0 + k1 * r1 + k2 * r2
        x0 = k1 * r2 - k2 * r1
        x1 = k2 * r0 - k0 * r2
        x2 = k0 * r1 - k1 * r0
        r[0, j, b] = c * r0 + s * x0 + omc * k0 * kd
        r[1, j, b] = c * r1 + s * x1 + omc * k1 * kd
        r[2, j, b] = c * r2 + s * x2 + omc * k2 * kd


@_jit
def _matrix_to_euler(r, b, euler):
    """sim.kinematics.matrix_to_euler of r[:, :, b] into euler[b]."""
    r02, r12, r22 = r[0, 2, b], r[1, 2, b], r[2, 2, b]
    h = math.hypot(r02, r22)
    euler[b, 0] = math.atan2(-r12, h)
    if h < 1e-12:
        euler[b, 1] = math.atan2(-r[2, 0, b], r[0, 0, b])
        euler[b, 2] = 0.0
    else:
        euler[b, 1] = math.atan2(r02, r22)
        euler[b, 2] = math.atan2(r[1, 0, b], r[1, 1, b])


@_jit
def _euler_to_matrix(rx, ry, rz, r, b):
    """sim.kinematics.euler_to_matrix into r[:, :, b]."""
    cx, cy, cz = math.cos(rx), math.cos(ry), math.cos(rz)
    sx, sy, sz = math.sin(rx), math.sin(ry), math.sin(rz)
    r[0, 0, b] = cy * cz + sy * sx * sz
    r[0, 1, b] = -cy * sz + sy * sx * cz
    r[0, 2, b] = sy * cx
    r[1, 0, b] = cx * sz
    r[1, 1, b] = cx * cz
    r[1, 2, b] = -sx
    r[2, 0, b] = -sy * cz + cy * sx * sz
    r[2, 1, b] = sy * sz + cy * sx * cz
    r[2, 2, b] = cy * cx


@_jit
def _aim_step(r, b, palm, obj, max_angle):
    """sim.aim.aim_step for scenario b: turns r[:, :, b] in place, returns whether it turned."""
    f0, f1, f2 = r[0, 2, b], r[1, 2, b], r[2, 2, b]
    d0, d1, d2 = obj[0] - palm[0], obj[1] - palm[1], obj[2] - palm[2]
    dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    scale = max(dist, _NO_TARGET)
    d0, d1, d2 = d0 / scale, d1 / scale, d2 / scale
    x0, x1, x2 = f1 * d2 - f2 * d1, f2 * d0 - f0 * d2, f0 * d1 - f1 * d0
    sin_t = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    cos_t = f0 * d0 + f1 * d1 + f2 * d2
    flip = sin_t < _ANTIPARALLEL
    if flip:
        k0, k1, k2 = r[0, 1, b], r[1, 1, b], r[2, 1, b]
    else:
        k0, k1, k2 = x0 / sin_t, x1 / sin_t, x2 / sin_t
    turn = min(math.atan2(sin_t, cos_t), max_angle)
    turned = dist > _NO_TARGET and turn > _NEGLIGIBLE and not (flip and cos_t > 0.0)
    if turned:
        _rotate_about(r, b, k0, k1, k2, turn)
        f0, f1, f2 = r[0, 2, b], r[1, 2, b], r[2, 2, b]
    # roll: the palm's +y toward world up, projected onto the plane ⟂ forward
    p0, p1, p2 = -f1 * f0, -f1 * f1, -f1 * f2
    p1 += 1.0
    y0, y1, y2 = r[0, 1, b], r[1, 1, b], r[2, 1, b]
    c0, c1, c2 = y1 * p2 - y2 * p1, y2 * p0 - y0 * p2, y0 * p1 - y1 * p0
    beta = math.atan2(c0 * f0 + c1 * f1 + c2 * f2, y0 * p0 + y1 * p1 + y2 * p2)
    roll = min(max(beta, -max_angle), max_angle)
    rolled = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2) > _NO_UP and abs(roll) > _NEGLIGIBLE
    if rolled:
        _rotate_about(r, b, f0, f1, f2, roll)
    return turned or rolled


@_jit
def _paper_step(euler, b, fwd, palm, obj, step_angle, r):
    """sim.aim.paper_step (Algorithm 4) for scenario b: euler[b] and r[:, :, b] in place; changed?"""
    b0, b1, b2 = obj[0] - palm[0], obj[1] - palm[1], obj[2] - palm[2]
    a0, a1, a2 = fwd[0], fwd[1], fwd[2]
    x0, x1, x2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    theta = math.atan2(math.sqrt(x0 * x0 + x1 * x1 + x2 * x2), a0 * b0 + a1 * b1 + a2 * b2)
    changed = False
    for i in range(2):
        toward = -b1 if i == 0 else b0
        sign = 0.0 if abs(toward) < _LEVEL else (1.0 if toward > 0.0 else (-1.0 if toward < 0.0 else 0.0))
        left = max(theta - abs(euler[b, i]), 0.0)
        new = euler[b, i] + sign * min(step_angle, left)
        changed = changed or new != euler[b, i]
        euler[b, i] = new
    _euler_to_matrix(euler[b, 0], euler[b, 1], euler[b, 2], r, b)
    return changed


@_jit
def _done_levels(col, fq, fin, b, done):
    """sim.fingers.done_levels for scenario b into done (3, 5)."""
    # the thumb (finger 0): proximal, intermediate
    done[2, 0] = False
    done[1, 0] = col[b, 2]
    done[0, 0] = col[b, 1] or done[1, 0]
    for f in range(1, 5):
        p = 3 + (f - 1) * 3
        done[2, f] = col[b, p + 2]
        done[1, f] = col[b, p + 1] or done[2, f]
        done[0, f] = col[b, p] or done[1, f]
    for f in range(5):
        for k in range(3):
            j = FLEX_INDEX[f, k]
            flex = 0.0 if j < 0 else fq[b, j]
            if flex >= fin[b, LF_UPPER0 + k, f] - _LIMIT_TOL:
                done[k, f] = True


@_jit
def _entry_angle(d2, a_, b_, c_, amp):
    """sim.fingers._entry_angle."""
    kappa = (d2 - a_) / max(amp, 1e-150)
    x = math.atan2(c_, b_) + math.acos(min(max(kappa, -1.0), 1.0))
    return x % _TWO_PI  # Python's float modulo, as np.mod: the result is in [0, 2π)


@_jit
def _finger_frame(fin, base_rot, fq, b, f, frame):
    """The finger's x, y, z axes in the palm frame into frame (3 axes, 3 components)."""
    abd = fq[b, ABD_INDEX[f]]
    if abd == fin[b, LF_ABD, f]:
        for a in range(3):
            for i in range(3):
                frame[a, i] = fin[b, LF_FRAME0 + 3 * a + i, f]
    else:  # sim.kinematics.frame_columns
        c, s = math.cos(abd), math.sin(abd)
        for i in range(3):
            x, y = base_rot[b, i, 0, f], base_rot[b, i, 1, f]
            frame[0, i] = c * x + s * y
            frame[1, i] = c * y - s * x
            frame[2, i] = base_rot[b, i, 2, f]


@_jit
def _planar_chain(fin, b, f, c, s, ja, jb, pa, pb):
    """sim.fingers._planar for finger f: joint k (the start of bone k; joint 0 is the knuckle, the
    plane's origin) at (ja[k], jb[k]) and particle k at (pa[k], pb[k]), from the bone directions
    (c[k], s[k]) = (cos Φk, sin Φk)."""
    ja[0], jb[0] = 0.0, 0.0
    ja[1] = fin[b, LF_LENGTH0, f] * c[0]
    jb[1] = fin[b, LF_LENGTH0, f] * s[0]
    ja[2] = ja[1] + fin[b, LF_LENGTH0 + 1, f] * c[1]
    jb[2] = jb[1] + fin[b, LF_LENGTH0 + 1, f] * s[1]
    for k in range(3):
        pa[k] = fin[b, LF_ELL0 + k, f] * c[k]
        pb[k] = fin[b, LF_ELL0 + k, f] * s[k]
        if k:
            pa[k] += ja[k]
            pb[k] += jb[k]


@_jit
def _place_finger(fin, b, f, frame, c, s, ja, jb, pa, pb, local_out, col_b):
    """Finger f's particles in the palm frame, knuckle + a·y + b·z (the sum in close_fingers)."""
    _planar_chain(fin, b, f, c, s, ja, jb, pa, pb)
    for k in range(3):
        p = SLOT_PARTICLE[f, k]
        if p >= 0:
            for i in range(3):
                local_out[i, col_b, p] = fin[b, LF_BASE0 + i, f] + pa[k] * frame[1, i] + pb[k] * frame[2, i]


@_jit
def _close_fingers(fin, base_rot, fq, b, done, ol, new_q, local_out, col_b, work):
    """sim.fingers.close_fingers for scenario b: new_q[b] (19) and local_out[:, col_b, :] (15).
    ``work``: scratch (WORK_ROWS, 3)."""
    delta, cos_d, sin_d = fin[b, LF_DELTA, 0], fin[b, LF_COS, 0], fin[b, LF_SIN, 0]
    frame, c, s, flex, cand = work[0:3], work[3], work[4], work[5], work[6]
    ja, jb, pa, pb = work[7], work[8], work[9], work[10]
    for i in range(3):
        local_out[i, col_b, 0] = 0.0
    for f in range(5):
        _finger_frame(fin, base_rot, fq, b, f, frame)
        r0 = ol[0] - fin[b, LF_BASE0, f]
        r1 = ol[1] - fin[b, LF_BASE0 + 1, f]
        r2 = ol[2] - fin[b, LF_BASE0 + 2, f]
        xo = r0 * frame[0, 0] + r1 * frame[0, 1] + r2 * frame[0, 2]
        ao = r0 * frame[1, 0] + r1 * frame[1, 1] + r2 * frame[1, 2]
        bo = r0 * frame[2, 0] + r1 * frame[2, 1] + r2 * frame[2, 2]
        base_d2 = xo * xo
        for k in range(3):
            j = FLEX_INDEX[f, k]
            flex[k] = 0.0 if j < 0 else fq[b, j]
        phi = 0.0
        for k in range(3):
            phi = flex[k] if k == 0 else phi + flex[k]
            c[k], s[k] = math.cos(phi), math.sin(phi)
        for k in range(3):
            if done[k, f]:
                continue
            limit = min(delta, max(fin[b, LF_UPPER0 + k, f] - flex[k], 0.0))
            if limit == 0.0:
                continue
            _planar_chain(fin, b, f, c, s, ja, jb, pa, pb)
            wa, wb = ja[k] - ao, jb[k] - bo  # joint k relative to the object (in-plane)
            for m in range(k, 3):  # the spheres of its subtree, relative to joint k
                va, vb = pa[m] - ja[k], pb[m] - jb[k]
                a_ = (base_d2 + wa * wa + wb * wb) + (va * va + vb * vb)
                b_ = 2.0 * (wa * va + wb * vb)
                c_ = 2.0 * (wb * va - wa * vb)
                start = a_ + b_
                end = a_ + b_ * cos_d + c_ * sin_d
                low = min(start, end)
                inward = c_ < 0.0
                amp = math.sqrt(b_ * b_ + c_ * c_)
                if inward and c_ * cos_d - b_ * sin_d > 0.0:
                    low = a_ - amp
                d2 = fin[b, LF_REACH20 + m, f]
                near = start <= fin[b, LF_TOUCH20 + m, f]
                if near and inward:
                    cand[m] = 0.0
                elif low <= d2 and not near:
                    cand[m] = _entry_angle(d2, a_, b_, c_, amp)
                else:
                    cand[m] = math.inf
            best = cand[k]
            for m in range(k + 1, 3):
                best = min(best, cand[m])
            stp = min(best, limit)
            flex[k] += stp
            cs, sn = math.cos(stp), math.sin(stp)
            for m in range(k, 3):
                cm, sm = c[m], s[m]
                c[m] = cm * cs - sm * sn
                s[m] = sm * cs + cm * sn
        _place_finger(fin, b, f, frame, c, s, ja, jb, pa, pb, local_out, col_b)
        for k in range(3):
            j = FLEX_INDEX[f, k]
            if j >= 0:
                new_q[b, j] = flex[k]


@_jit
def _local_components(fin, base_rot, fq, b, local_out, col_b, work):
    """sim.kinematics.local_components for scenario b (cos/sin of the cumulative angles)."""
    frame, c, s = work[0:3], work[3], work[4]
    ja, jb, pa, pb = work[7], work[8], work[9], work[10]
    for i in range(3):
        local_out[i, col_b, 0] = 0.0
    for f in range(5):
        _finger_frame(fin, base_rot, fq, b, f, frame)
        phi = 0.0
        for k in range(3):
            j = FLEX_INDEX[f, k]
            flex = 0.0 if j < 0 else fq[b, j]
            phi = flex if k == 0 else phi + flex
            c[k], s[k] = math.cos(phi), math.sin(phi)
        _place_finger(fin, b, f, frame, c, s, ja, jb, pa, pb, local_out, col_b)


@_jit
def _object_external(par, b, obj, vo, ground_on, coupled, lifting, out):
    """sim.forces.object_external: gravity, the ground spring (end of step) and friction, into out."""
    dt = par[b, P_DT]
    out[0], out[1], out[2] = 0.0, par[b, P_WEIGHT_Y], 0.0
    depth = par[b, P_RO] - (obj[1] + vo[1] * dt)
    if ground_on and depth > 0.0:
        m = par[b, P_MT] if coupled else par[b, P_MO]
        other = out[1] + (par[b, P_LIFT_FORCE] if coupled and lifting else 0.0)
        damping = par[b, P_DAMPING]
        spring = (par[b, P_K] * depth - damping * (vo[1] + other * dt / m)) / (1.0 + damping * dt / m)
        spring = max(spring, 0.0)
        out[1] += spring
        speed = math.sqrt(vo[0] * vo[0] + vo[2] * vo[2])
        friction = min(par[b, P_FRICTION] * spring, m * speed / dt)
        friction /= max(speed, 1e-12)
        out[0] -= friction * vo[0]
        out[2] -= friction * vo[2]


@_jit
def _approach_force(par, b, reach_palm, rot, palm, vp, obj, vo, out):
    """sim.forces.approach_force into out."""
    dt, m_h = par[b, P_DT], par[b, P_MH]
    for i in range(3):
        out[i] = (obj[i] + vo[i] * dt) - (palm[i] + vp[i] * dt)  # d, then the force
    dist = _norm3(out[0], out[1], out[2])
    top = par[b, P_APPROACH_SPEED]
    if par[b, P_ROT_PAPER] == 0.0:
        facing = (rot[0, 2, b] * out[0] + rot[1, 2, b] * out[1] + rot[2, 2, b] * out[2]) / max(dist, 1e-12)
        top = top * max(facing, 0.0)
    speed = min(top, 0.5 * max(dist - reach_palm, 0.0) / dt)
    per = speed / max(dist, 1e-12)
    for i in range(3):
        out[i] = m_h * (out[i] * per - vp[i]) / dt


@_jit
def _carry_force(par, b, target, palm, vp, held, f_obj, out):
    """sim.forces.carry_force toward target (3,) into out."""
    dt = par[b, P_DT]
    for i in range(3):
        out[i] = target[i] - (palm[i] + vp[i] * dt)  # e, then the force
    dist = _norm3(out[0], out[1], out[2])
    per = min(par[b, P_CARRY_SPEED], dist / _CARRY_TAU) / max(dist, 1e-12)
    m = par[b, P_MT] if held else par[b, P_MH]
    for i in range(3):
        out[i] = m * (out[i] * per - vp[i]) / dt
        if held:
            out[i] -= f_obj[i]
    cap = min(1.0, par[b, P_LIFT_FORCE] / max(_norm3(out[0], out[1], out[2]), 1e-12))
    for i in range(3):
        out[i] *= cap


@_jit
def _transfer(par, b, f_arm, f_obj, vp, vo, first, f_palm, f_obj_t, stored):
    """sim.forces.transfer (Algorithm 3: massAdjust, and inst's velocity equalisation) for a held object."""
    dt, m_h, m_o, m_t = par[b, P_DT], par[b, P_MH], par[b, P_MO], par[b, P_MT]
    for i in range(3):
        mass_adjust = (m_o * f_arm[i] - m_h * f_obj[i]) / m_t
        f_palm[i] = f_arm[i] - mass_adjust
        f_obj_t[i] = f_obj[i] + mass_adjust
        stored[i] = mass_adjust
        if first:
            v_common = (m_h * vp[i] + m_o * vo[i]) / m_t
            f_palm[i] = f_palm[i] + m_h * (v_common - vp[i]) / dt
            f_obj_t[i] = f_obj_t[i] + m_o * (v_common - vo[i]) / dt


@_jit
def _may_reach(par, b, vp, vo, gap):
    """sim.contact.may_reach."""
    speed = _norm3(vo[0], vo[1], vo[2]) + _norm3(vp[0], vp[1], vp[2]) + par[b, P_SPEED_BOUND]
    g_min = gap[b, 0]
    for i in range(1, N_HAND):
        g_min = min(g_min, gap[b, i])
    return g_min < speed * (2.0 * par[b, P_DT]) + par[b, P_EPS_MAX]


@_jit
def _cancel_into_hand(par, b, pos, gap, obj, vo, vp, f_palm, f_obj_t, stored):
    """sim.contact.cancel_into_hand (Algorithm 5 for the object), added to f_obj_t and stored."""
    dt, m_o = par[b, P_DT], par[b, P_MO]
    dt_m = dt / m_o
    # the object's predicted velocity relative to the palm's next one
    dt_mh = par[b, P_DT_MH]
    u0 = vo[0] + f_obj_t[0] * dt_m - (vp[0] + f_palm[0] * dt_mh)
    u1 = vo[1] + f_obj_t[1] * dt_m - (vp[1] + f_palm[1] * dt_mh)
    u2 = vo[2] + f_obj_t[2] * dt_m - (vp[2] + f_palm[2] * dt_mh)
    s0 = s1 = s2 = 0.0
    for p in range(N_HAND):
        n0, n1, n2 = obj[0] - pos[0, b, p], obj[1] - pos[1, b, p], obj[2] - pos[2, b, p]
        length = max(_norm3(n0, n1, n2), 1e-12)
        n0, n1, n2 = n0 / length, n1 / length, n2 / length
        closing = (vo[0] - vp[0]) * n0 + (vo[1] - vp[1]) * n1 + (vo[2] - vp[2]) * n2
        gap_next = gap[b, p] + closing * dt
        into = min(u0 * n0 + u1 * n1 + u2 * n2 + max(gap_next, 0.0) / dt, 0.0)
        s0 += into * n0
        s1 += into * n1
        s2 += into * n2
    k = -(m_o / dt)
    for i, total in enumerate((s0, s1, s2)):
        f_obj_t[i] += k * total
        stored[i] += k * total


@_jit
def _step_batch(
    par,
    reach,
    eps,
    fin,
    base_rot,
    rest,
    t,
    phase,
    pos,
    vel,
    col,
    gap,
    q,
    rot,
    local,
    inst,
    ground_on,
    lift_start,
    target,
    t_n,
    phase_n,
    pos_n,
    vel_n,
    force_n,
    stored_n,
    col_n,
    gap_n,
    q_n,
    rot_n,
    local_n,
    inst_n,
    ground_n,
    lift_n,
    target_n,
):
    """One step of every scenario: from the state's arrays (the first row of arguments after the
    model's) into the new state's (``*_n``, same layouts); see sim.step.step_numpy, sections 1–6."""
    nb = t.shape[0]
    n_q = q.shape[1]
    done = np.empty((3, 5), dtype=np.bool_)
    euler = np.empty((nb, 3))
    fq = q[:, FINGER_Q0:]
    new_fq = np.empty((nb, n_q - FINGER_Q0))
    rot_n[...] = rot  # the fields the phases below change only sometimes
    local_n[...] = local
    lift_n[...] = lift_start
    target_n[...] = target
    work = np.empty((WORK_ROWS, 3))  # the finger chain's scratch
    vectors = np.empty((13, 3))  # this scenario's 3-vectors, reused
    palm, obj, vp, vo, palm_new, obj_new = (
        vectors[0],
        vectors[1],
        vectors[2],
        vectors[3],
        vectors[4],
        vectors[5],
    )
    f_obj, f_arm, f_palm, f_obj_t, st = vectors[6], vectors[7], vectors[8], vectors[9], vectors[10]
    ol, fwd = vectors[11], vectors[12]  # the object in the palm frame; Algorithm 4's start forward
    for b in range(nb):
        dt = par[b, P_DT]
        for i in range(3):
            palm[i] = pos[i, b, 0]
            obj[i] = pos[i, b, N_HAND]
            vp[i] = vel[i, b, 0]
            vo[i] = vel[i, b, N_HAND]
        for i in range(3):
            euler[b, i] = q[b, 3 + i]
        for j in range(n_q - FINGER_Q0):
            new_fq[b, j] = fq[b, j]

        # 1. phases, from this state's flags
        ph = phase[b]
        if ph == APPROACH and col[b, 0]:
            ph = CLOSE
        closing = False
        if ph == CLOSE:
            _done_levels(col, fq, fin, b, done)
            all_done = True
            for k in range(3):
                for f in range(5):
                    all_done = all_done and done[k, f]
            if all_done:
                ph = LIFT
                lift_n[b] = palm[1]
            else:
                closing = True
        if ph == LIFT and palm[1] - lift_n[b] >= par[b, P_LIFT_HEIGHT]:
            ph = CARRY
            for i in range(3):
                target_n[b, i] = par[b, P_CARRY_TO + i] if par[b, P_HAS_CARRY] != 0.0 else palm[i]
        if ph >= CLOSE and ph <= CARRY and t[b] + 0.5 * dt >= par[b, P_RELEASE_AT]:
            if math.isnan(target_n[b, 0]):
                for i in range(3):
                    target_n[b, i] = palm[i]
            closing = False
            ph = RELEASE
        phase_n[b] = ph

        # 2. forces (pass 1), all from the current state
        g_on = ground_on[b] and not (par[b, P_GROUND_PAPER] != 0.0 and col[b, N_HAND])
        ground_n[b] = g_on
        back = col[b, 0] or col[b, 1] or col[b, 2]
        front = False
        for i in range(3, N_HAND):
            front = front or col[b, i]
        coupled = back and front and (ph == LIFT or ph == CARRY)
        _object_external(par, b, obj, vo, g_on, coupled, ph == LIFT, f_obj)
        if ph == APPROACH:
            _approach_force(par, b, reach[b, 0], rot, palm, vp, obj, vo, f_arm)
        elif ph == CLOSE:  # sim.forces.stop_force
            for i in range(3):
                f_arm[i] = vp[i] * (-par[b, P_MH] / dt)
        elif ph == LIFT:  # sim.forces.lift_force
            f_arm[0], f_arm[1], f_arm[2] = 0.0, par[b, P_LIFT_FORCE], 0.0
        else:  # carry, release
            _carry_force(par, b, target_n[b], palm, vp, coupled, f_obj, f_arm)
        if coupled:
            _transfer(par, b, f_arm, f_obj, vp, vo, inst[b], f_palm, f_obj_t, st)
        else:
            for i in range(3):
                f_palm[i] = f_arm[i]
                f_obj_t[i] = f_obj[i]
                st[i] = 0.0
            if _may_reach(par, b, vp, vo, gap):
                _cancel_into_hand(par, b, pos, gap, obj, vo, vp, f_palm, f_obj_t, st)

        # 3. explicit Euler (pass 2): new velocities from the forces, new positions from the old velocities
        for i in range(3):
            palm_new[i] = palm[i] + vp[i] * dt
            obj_new[i] = obj[i] + vo[i] * dt

        # 4. kinematic motion: palm rotation (approach), finger joints (close / release)
        moved = False
        if ph == APPROACH:
            if par[b, P_ROT_PAPER] != 0.0:
                for i in range(3):
                    fwd[i] = par[b, P_START_FWD + i]
                moved = _paper_step(euler, b, fwd, palm_new, obj_new, par[b, P_AIM_STEP], rot_n)
            else:
                moved = _aim_step(rot_n, b, palm_new, obj_new, par[b, P_AIM_STEP])
                if moved:
                    _matrix_to_euler(rot_n, b, euler)
        if closing:
            for j in range(3):
                ol[j] = (
                    (obj_new[0] - palm_new[0]) * rot_n[0, j, b]
                    + (obj_new[1] - palm_new[1]) * rot_n[1, j, b]
                    + (obj_new[2] - palm_new[2]) * rot_n[2, j, b]
                )
            _close_fingers(fin, base_rot, fq, b, done, ol, new_fq, local_n, b, work)
            flexed = False
            for j in range(n_q - FINGER_Q0):
                flexed = flexed or new_fq[b, j] != fq[b, j]
            if flexed:
                moved = True
            else:
                for i in range(3):
                    for p in range(N_HAND):
                        local_n[i, b, p] = local[i, b, p]
        elif ph == RELEASE:  # sim.fingers.open_fingers
            delta = fin[b, LF_DELTA, 0]
            flexed = False
            for j in range(n_q - FINGER_Q0):
                new_fq[b, j] = fq[b, j] + min(max(rest[b, j] - fq[b, j], -delta), delta)
                flexed = flexed or new_fq[b, j] != fq[b, j]
            if flexed:
                moved = True
                _local_components(fin, base_rot, new_fq, b, local_n, b, work)

        # 5. forward kinematics (Algorithm 2) of the phalanges, or their translation with the palm
        if moved:
            for i in range(3):
                for p in range(N_HAND):
                    pos_n[i, b, p] = (
                        rot_n[i, 0, b] * local_n[0, b, p]
                        + rot_n[i, 1, b] * local_n[1, b, p]
                        + rot_n[i, 2, b] * local_n[2, b, p]
                        + palm_new[i]
                    )
        else:
            for i in range(3):
                shift = palm_new[i] - palm[i]
                for p in range(N_HAND):
                    pos_n[i, b, p] = pos[i, b, p] + shift
        inv_dt = par[b, P_INV_DT]
        for i in range(3):
            pos_n[i, b, N_HAND] = obj_new[i]
            for p in range(N_HAND + 1):
                vel_n[i, b, p] = (pos_n[i, b, p] - pos[i, b, p]) * inv_dt
            vel_n[i, b, 0] = vp[i] + f_palm[i] * par[b, P_DT_MH]
            vel_n[i, b, N_HAND] = vo[i] + f_obj_t[i] * par[b, P_DT_MO]
            for p in range(N_HAND):
                force_n[i, b, p] = f_palm[i]
                stored_n[i, b, p] = -st[i]
            force_n[i, b, N_HAND] = f_obj_t[i]
            stored_n[i, b, N_HAND] = st[i]

        # 6. contacts of the new positions; the state's remaining fields
        anyc = False
        for p in range(N_HAND):
            d0 = pos_n[0, b, p] - obj_new[0]
            d1 = pos_n[1, b, p] - obj_new[1]
            d2 = pos_n[2, b, p] - obj_new[2]
            g = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - reach[b, p]
            gap_n[b, p] = g
            col_n[b, p] = g < eps[b, p]
            anyc = anyc or col_n[b, p]
        col_n[b, N_HAND] = anyc
        for i in range(3):
            q_n[b, i] = palm_new[i]
            q_n[b, 3 + i] = euler[b, i]
        for j in range(n_q - FINGER_Q0):
            q_n[b, FINGER_Q0 + j] = new_fq[b, j]
        t_n[b] = t[b] + dt
        inst_n[b] = not coupled
