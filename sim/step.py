"""One simulation step for a batch of scenarios: ``step(model, state) -> state`` (pure).

Order (the paper's Algorithm 1, with Algorithms 2–5 in their places):

1. **Phases** advance per scenario from the state's own flags (masks, never a branch on one scenario):
   approach -> close when the palm is in contact; close -> lift when every flexion joint is done
   (its subtree touches the object or it is at its limit: "all hand particles collided"); lift -> carry
   when the palm has risen ``hand.lift_height``; close/lift/carry -> release at ``release_at``.
2. **Forces** (pass 1), all from the current state: the arm's force on the palm for its phase, gravity
   and the ground spring on the object, the collision cancellation (Algorithm 5) and the force transfer
   (Algorithm 3) — see ``sim.forces`` and ``sim.contact``.
3. **Integration** (pass 2), explicit forward Euler for the dynamic particles (palm, object):
   ``v_new = v + F/m·dt``, ``p_new = p + v·dt`` with the *old* v, then both are swapped in.
4. **Kinematic motion** at the new positions: the palm turns toward the object while approaching
   (``sim.aim``); finger joints close with in-step contact (``sim.fingers``) or open in release.
5. **Forward kinematics** (Algorithm 2) places the 14 phalanges from the palm; their velocities are the
   position change over dt and their force/stored force are the palm's (the paper: "the force of the
   palm particle"). While no finger joint moves, the chain's end effectors in the palm frame are reused
   (the paper's point that they need no recomputation during the palm's dynamic motion).
6. **Contacts** of the new positions (gaps and contact flags) are stored in the new state.

Two implementations. :func:`step_numpy` below is the reference, vectorised over the batch;
``sim.kernel`` is its compiled twin (the same formulas per scenario, numba), which ``step`` runs by
default (``sim.backend``). Tests check that the two agree step by step.

Performance of the reference. Phase-specific work (aiming, finger contact, forward kinematics, the
object's contact cancellation) runs only on the scenarios that need it: the whole batch when all of
them do (always for B = 1), else the subset, gathered and scattered back. Phases are counted once per step
(``np.bincount``), so the guards are plain Python ints, never a branch on one scenario's value. When
a scenario's palm neither turned nor flexed a finger in this step, its phalanges are translated with
the palm instead of recomputing Algorithm 2. Vectors are component-first ``(3, B[, N])`` arrays.
"""

from __future__ import annotations

import numpy as np

from . import aim, contact, fingers, forces
from .kinematics import FINGER_Q0, local_components, matrix_to_euler, world_components
from .model import Model
from .names import OBJECT_INDEX
from .state import APPROACH, CARRY, CLOSE, LIFT, RELEASE, State, assemble

N_HAND = OBJECT_INDEX
_N_PHASES = 5


def _count(phase: np.ndarray) -> list[int]:
    return np.bincount(phase, minlength=_N_PHASES).tolist()


def _true(mask: np.ndarray) -> int:
    """Number of True in a bool array (faster than ``.sum()``/``.any()`` on small arrays)."""
    return mask.tobytes().count(1)


def _subset(count: int, batch: int, mask: np.ndarray) -> np.ndarray | None:
    """Rows of ``mask`` (None when it is the whole batch)."""
    return None if count == batch else np.flatnonzero(mask)


def step(model: Model, state: State) -> State:
    """Advance every scenario of the batch by its dt. Pure: ``state`` is not modified.

    Runs the implementation :func:`sim.backend.step_function` chooses: the compiled twin in
    :mod:`sim.kernel` (the default) or :func:`step_numpy`, the reference below."""
    from .backend import step_function

    return step_function()(model, state)


def step_numpy(model: Model, state: State) -> State:
    """The reference step, vectorised over the batch in numpy. Pure: ``state`` is not modified."""
    batch, dt = model.batch, model.dt
    pos = state.pos.transpose(2, 0, 1)  # (3, B, 16)
    vel = state.vel.transpose(2, 0, 1)
    palm, obj = pos[:, :, 0], pos[:, :, OBJECT_INDEX]
    v_palm, v_obj = vel[:, :, 0], vel[:, :, OBJECT_INDEX]
    collided = state.collided
    finger_q = state.q[:, FINGER_Q0:]

    # 1. phases, from this state's flags
    phase, lift_start, arm_target = state.phase, state.lift_start, state.arm_target
    n = _count(phase)
    if n[APPROACH]:
        phase = np.where((phase == APPROACH) & collided[:, 0], CLOSE, phase)
        n = _count(phase)
    close_rows, done = None, None
    if n[CLOSE]:
        close_rows = _subset(n[CLOSE], batch, phase == CLOSE)
        sub_c = slice(None) if close_rows is None else close_rows
        done = fingers.done_levels(model, collided[sub_c], finger_q[sub_c], close_rows)
        all_done = done.all(axis=(0, 2))
        if _true(all_done):
            to_lift = np.zeros(batch, dtype=bool)
            to_lift[sub_c] = all_done
            phase = np.where(to_lift, LIFT, phase)
            lift_start = np.where(to_lift, palm[1], lift_start)
            keep = ~all_done
            close_rows = np.flatnonzero(keep) if close_rows is None else close_rows[keep]
            done = done[:, keep]
            n = _count(phase)
    if n[LIFT]:
        to_carry = (phase == LIFT) & (palm[1] - lift_start >= model.lift_height)
        if _true(to_carry):
            phase = np.where(to_carry, CARRY, phase)
            target = np.where(model.has_carry[:, None], model.carry_to, palm.T)
            arm_target = np.where(to_carry[:, None], target, arm_target)
            n = _count(phase)
    if model.any_release and (n[CLOSE] or n[LIFT] or n[CARRY]):
        to_release = (phase >= CLOSE) & (phase <= CARRY) & (state.t + 0.5 * dt >= model.release_at)
        if _true(to_release):
            hold_here = to_release & np.isnan(arm_target[:, 0])
            arm_target = np.where(hold_here[:, None], palm.T, arm_target)
            if n[CLOSE] and close_rows is not None:
                keep = ~to_release[close_rows]
                close_rows, done = close_rows[keep], done[:, keep]
            elif n[CLOSE]:
                keep = ~to_release
                close_rows, done = np.flatnonzero(keep), done[:, keep]
            phase = np.where(to_release, RELEASE, phase)
            n = _count(phase)

    # 2. forces (pass 1), all from the current state
    ground_on = state.ground_on
    if model.any_paper_ground:
        ground_on = ground_on & ~(model.ground_paper & collided[:, OBJECT_INDEX])
    n_hold = n[LIFT] + n[CARRY]
    if n_hold:
        coupled = contact.held(collided)
        if n_hold < batch:
            coupled &= (phase == LIFT) | (phase == CARRY)
    else:
        coupled = np.zeros(batch, dtype=bool)
    n_coupled = _true(coupled)
    if n_coupled:  # the ground spring's damping sees the pair (and the lift force) move
        lifting = None if n[LIFT] == 0 else (phase == LIFT)
        f_obj = forces.object_external(model, obj, v_obj, ground_on, coupled=coupled, lifting=lifting)
    else:
        f_obj = forces.object_external(model, obj, v_obj, ground_on)
    f_arm = None  # the arm's force for each phase; a phase that is the whole batch needs no select
    if n[APPROACH]:
        f_arm = forces.approach_force(model, palm, v_palm, obj, v_obj, state.rot[:, :, 2].T)
        if n[APPROACH] < batch:
            f_arm = np.where(phase == APPROACH, f_arm, 0.0)
    if n[CLOSE]:
        f = forces.stop_force(model, v_palm)
        f_arm = f if n[CLOSE] == batch else np.where(phase == CLOSE, f, 0.0 if f_arm is None else f_arm)
    if n[LIFT]:
        f = forces.lift_force(model)
        f_arm = f if n[LIFT] == batch else np.where(phase == LIFT, f, 0.0 if f_arm is None else f_arm)
    if n[CARRY] or n[RELEASE]:
        f = forces.carry_force(model, palm, v_palm, arm_target.T, coupled, f_obj, all_held=n_coupled == batch)
        n_arm = n[CARRY] + n[RELEASE]
        f_arm = f if n_arm == batch else np.where(phase >= CARRY, f, 0.0 if f_arm is None else f_arm)
    if n_coupled:
        f_palm, f_obj_total, stored = forces.transfer(
            model, f_arm, f_obj, v_palm, v_obj, coupled, state.inst, all_coupled=n_coupled == batch
        )
    else:
        f_palm, f_obj_total, stored = f_arm, f_obj, np.zeros((3, batch))
    if n_coupled < batch:
        loose = contact.may_reach(model, v_palm, v_obj, state.gap) & ~coupled
        n_loose = _true(loose)
    else:
        n_loose = 0
    if n_loose:
        rows = None if n_loose == batch else np.flatnonzero(loose)
        sub = slice(None) if rows is None else rows
        v_next = v_palm[:, sub] + f_palm[:, sub] * model.dt_palm_mass[sub]
        cancel = contact.cancel_into_hand(
            pos[:, sub],
            vel[:, sub],
            state.gap[sub],
            f_obj_total[:, sub],
            v_next,
            model.object_mass[sub],
            dt[sub],
        )
        if rows is None:
            f_obj_total, stored = f_obj_total + cancel, stored + cancel
        else:
            f_obj_total, stored = f_obj_total.copy(), stored.copy()
            f_obj_total[:, rows] += cancel
            stored[:, rows] += cancel

    # 3. explicit Euler (pass 2): new velocities from the forces, new positions from the old velocities
    palm_new = palm + v_palm * dt
    obj_new = obj + v_obj * dt
    v_palm_new = v_palm + f_palm * model.dt_palm_mass
    v_obj_new = v_obj + f_obj_total * model.dt_object_mass

    # 4. kinematic motion: palm rotation (approach), finger joints (close / release)
    rot = state.rot.transpose(1, 2, 0)  # (3, 3, B)
    euler = state.q[:, 3:FINGER_Q0]
    moved = np.zeros(batch, dtype=bool)  # palm turned or a finger joint moved: recompute Algorithm 2
    if n[APPROACH]:
        rows = _subset(n[APPROACH], batch, phase == APPROACH)
        sub = slice(None) if rows is None else rows
        rot_a, euler_a, turned = _turn(
            model, rot[..., sub], euler[sub], palm_new[:, sub], obj_new[:, sub], sub
        )
        if _true(turned):
            if rows is None:
                rot, euler = rot_a, euler_a
            else:
                rot, euler = rot.copy(), euler.copy()
                rot[..., rows], euler[rows] = rot_a, euler_a
            moved[sub] = turned
    local = state.local.transpose(2, 0, 1)  # (3, B, 15)
    new_q, closed_local = None, None
    if n[CLOSE]:
        sub = slice(None) if close_rows is None else close_rows
        d = obj_new[:, sub] - palm_new[:, sub]
        obj_local = (d[:, None, :] * rot[..., sub]).sum(axis=0)  # Rᵀ (o − p), (3, n)
        q_c, local_c = fingers.close_fingers(model, finger_q[sub], done, obj_local, close_rows)
        new_q = _put(new_q, finger_q, sub, q_c)
        closed_local = (sub, local_c)
    if n[RELEASE]:
        rows = _subset(n[RELEASE], batch, phase == RELEASE)
        sub = slice(None) if rows is None else rows
        new_q = _put(new_q, finger_q, sub, fingers.open_fingers(model, finger_q[sub], rows))
    if new_q is not None:
        flexed = (new_q != finger_q).any(axis=1)
        if _true(flexed):
            moved |= flexed
            if closed_local is not None and isinstance(closed_local[0], slice):
                local = closed_local[1]  # the whole batch closed: its chain is already placed
            else:
                local = local.copy()
                if closed_local is not None:
                    local[:, closed_local[0]] = closed_local[1]
                opened = flexed & (phase == RELEASE)
                if _true(opened):
                    rows = np.flatnonzero(opened)
                    local[:, rows] = local_components(model, new_q[rows], rows)
        finger_q = new_q

    # 5. forward kinematics of the phalanges (or their translation with the palm); velocity, forces
    count = _true(moved)
    if count == batch:
        pos_new = np.empty((3, batch, OBJECT_INDEX + 1))
        pos_new[:, :, :N_HAND] = world_components(palm_new, rot, local)
    else:  # translate everything with the palm (whole rows: contiguous), then place what moved
        pos_new = pos + (palm_new - palm)[:, :, None]
        if count:
            rows = np.flatnonzero(moved)
            pos_new[:, rows, :N_HAND] = world_components(palm_new[:, rows], rot[..., rows], local[:, rows])
    pos_new[:, :, OBJECT_INDEX] = obj_new
    vel_new = pos_new - pos
    vel_new *= model.inv_dt[:, None]
    vel_new[:, :, 0] = v_palm_new
    vel_new[:, :, OBJECT_INDEX] = v_obj_new
    force = np.empty_like(pos_new)
    force[:, :, :N_HAND] = f_palm[:, :, None]
    force[:, :, OBJECT_INDEX] = f_obj_total
    stored_force = np.empty_like(pos_new)
    stored_force[:, :, :N_HAND] = -stored[:, :, None]
    stored_force[:, :, OBJECT_INDEX] = stored

    # 6. contacts of the new positions
    gap = contact.gaps_components(model, pos_new)
    q = np.empty((batch, FINGER_Q0 + finger_q.shape[1]))
    q[:, :3] = palm_new.T
    q[:, 3:FINGER_Q0] = euler
    q[:, FINGER_Q0:] = finger_q
    return assemble(
        t=state.t + dt,
        phase=phase,
        pos=pos_new.transpose(1, 2, 0),
        vel=vel_new.transpose(1, 2, 0),
        force=force.transpose(1, 2, 0),
        stored_force=stored_force.transpose(1, 2, 0),
        collided=contact.contact_flags(model, gap),
        gap=gap,
        q=q,
        rot=rot.transpose(2, 0, 1),
        local=local.transpose(1, 2, 0),
        inst=~coupled,
        ground_on=ground_on,
        lift_start=lift_start,
        arm_target=arm_target,
    )


def _put(out: np.ndarray | None, base: np.ndarray, rows, part: np.ndarray) -> np.ndarray:
    """``base`` (batch first) with ``rows`` replaced by ``part`` (into ``out`` if it is a copy already)."""
    if isinstance(rows, slice):
        return part
    if out is None:
        out = base.copy()
    out[rows] = part
    return out


def _turn(model: Model, rot, euler, palm, obj, sub) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Palm rotation for approaching scenarios ``sub``: (rotation (3, 3, n), Euler (n, 3), turned (n,))."""
    step_angle = model.aim_step[sub]
    if model.any_paper_rotation:
        paper = model.rotation_paper[sub]
    if not model.all_paper_rotation:
        angle = np.where(paper, 0.0, step_angle) if model.any_paper_rotation else step_angle
        rot_new, turned = aim.aim_step(rot, palm, obj, angle)
        if _true(turned):
            euler = np.where(turned[:, None], matrix_to_euler(rot_new.transpose(2, 0, 1)), euler)
        rot = rot_new
    else:
        turned = np.zeros(euler.shape[0], dtype=bool)
    if model.any_paper_rotation:
        angle = np.where(paper, step_angle, 0.0)
        euler_p, rot_p = aim.paper_step(euler, model.start_forward[sub].T, palm, obj, angle)
        changed = paper & (euler_p != euler).any(axis=1)
        euler = np.where(paper[:, None], euler_p, euler)
        rot = np.where(paper, rot_p, rot)
        turned = turned | changed
    return rot, euler, turned
