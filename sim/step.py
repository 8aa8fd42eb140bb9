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
6. **Contacts** of the new positions (gaps, flags, done joints, held) are stored in the new state.

Work for a phase no scenario of the batch is in is skipped (``if mask.any()``: a batch-level test).
"""

from __future__ import annotations

import numpy as np

from . import aim, contact, fingers, forces
from .kinematics import FINGER_Q0, local_positions, matrix_to_euler
from .model import Model
from .names import OBJECT_INDEX
from .state import APPROACH, CARRY, CLOSE, LIFT, RELEASE, State

_HALF = 0.5


def advance_phases(model: Model, state: State) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """New ``(phase, lift_start, arm_target)`` from the state's flags (step 1)."""
    phase = state.phase
    palm = state.pos[:, 0]
    phase = np.where((phase == APPROACH) & state.collided[:, 0], CLOSE, phase)
    to_lift = (phase == CLOSE) & state.done.all(axis=1)
    phase = np.where(to_lift, LIFT, phase)
    lift_start = np.where(to_lift, palm[:, 1], state.lift_start)
    to_carry = (phase == LIFT) & (palm[:, 1] - lift_start >= model.lift_height)
    phase = np.where(to_carry, CARRY, phase)
    to_release = (phase >= CLOSE) & (phase <= CARRY) & (state.t + _HALF * model.dt >= model.release_at)
    phase = np.where(to_release, RELEASE, phase).astype(np.int8)
    arm_target = state.arm_target
    if (to_carry | to_release).any():
        hold_here = to_release & np.isnan(arm_target[:, 0])
        target = np.where(model.has_carry[:, None], model.carry_to, palm)
        arm_target = np.where(to_carry[:, None], target, arm_target)
        arm_target = np.where(hold_here[:, None], palm, arm_target)
    return phase, lift_start, arm_target


def _arm_force(model: Model, state: State, phase: np.ndarray, arm_target, coupled, f_obj) -> np.ndarray:
    """The arm's force on the palm for each scenario's phase (``sim.forces``), ``(B, 3)`` N."""
    palm, v_palm = state.pos[:, 0], state.vel[:, 0]
    obj, v_obj = state.pos[:, OBJECT_INDEX], state.vel[:, OBJECT_INDEX]
    out = np.zeros((model.batch, 3))
    approach = phase == APPROACH
    if approach.any():
        out = np.where(approach[:, None], forces.approach_force(model, palm, v_palm, obj, v_obj), out)
    close = phase == CLOSE
    if close.any():
        out = np.where(close[:, None], forces.stop_force(model, v_palm), out)
    lift = phase == LIFT
    if lift.any():
        out = np.where(lift[:, None], forces.lift_force(model), out)
    moving = phase >= CARRY
    if moving.any():
        carry = forces.carry_force(model, palm, v_palm, arm_target, coupled, f_obj)
        out = np.where(moving[:, None], carry, out)
    return out


def step(model: Model, state: State) -> State:
    """Advance every scenario of the batch by its dt. Pure: ``state`` is not modified."""
    dt = model.dt[:, None]
    phase, lift_start, arm_target = advance_phases(model, state)

    # 2. forces (pass 1)
    palm, obj = state.pos[:, 0], state.pos[:, OBJECT_INDEX]
    v_palm, v_obj = state.vel[:, 0], state.vel[:, OBJECT_INDEX]
    ground_on = state.ground_on & ~(model.ground_paper & state.collided[:, OBJECT_INDEX])
    coupled = state.held & ((phase == LIFT) | (phase == CARRY))
    f_obj = forces.object_external(model, obj, v_obj, ground_on)
    f_arm = _arm_force(model, state, phase, arm_target, coupled, f_obj)
    f_palm, f_obj_total, mass_adjust = forces.transfer(
        model, f_arm, f_obj, v_palm, v_obj, coupled, state.inst
    )
    loose = ~coupled & contact.may_reach(model, state.vel, state.gap)
    if loose.any():
        v_palm_next = v_palm + f_palm * (dt / model.mass[:, 0, None])
        cancel = contact.cancel_into_hand(model, state.pos, state.vel, state.gap, f_obj_total, v_palm_next)
        cancel = np.where(loose[:, None], cancel, 0.0)
        f_obj_total = f_obj_total + cancel
        stored = mass_adjust + cancel
    else:
        stored = mass_adjust

    # 3. explicit Euler (pass 2): new velocities from the forces, new positions from the old velocities
    palm_new = palm + v_palm * dt
    obj_new = obj + v_obj * dt
    v_palm_new = v_palm + f_palm * (dt / model.mass[:, 0, None])
    v_obj_new = v_obj + f_obj_total * (dt / model.mass[:, OBJECT_INDEX, None])

    # 4. kinematic motion: palm rotation (approach), finger joints (close / release)
    approach = phase == APPROACH
    euler = state.q[:, 3:FINGER_Q0]
    rot = state.rot
    if approach.any():
        step_angle = np.where(approach, model.aim_rate * model.dt, 0.0)
        paper = model.rotation_paper
        if (~paper).any():
            rot = aim.aim_step(rot, palm_new, obj_new, np.where(paper, 0.0, step_angle))
            euler = np.where(paper[:, None], euler, matrix_to_euler(rot))
        if paper.any():
            euler_p, rot_p = aim.paper_step(euler, model.start_forward, palm_new, obj_new, step_angle)
            euler = np.where(paper[:, None], euler_p, euler)
            rot = np.where(paper[:, None, None], rot_p, rot)
    finger_q = state.q[:, FINGER_Q0:]
    local = state.local
    closing = phase == CLOSE
    opening = phase == RELEASE
    if closing.any():
        obj_local = ((obj_new - palm_new)[:, None, :] @ rot)[:, 0, :]  # Rᵀ (o − p)
        finger_q = fingers.close_fingers(model, finger_q, state.done, obj_local, closing)
    if opening.any():
        finger_q = fingers.open_fingers(model, finger_q, opening)
    if closing.any() or opening.any():
        local = local_positions(model, finger_q)

    # 5. forward kinematics of the phalanges; their velocity, force and stored force
    hand = palm_new[:, None, :] + local @ np.swapaxes(rot, 1, 2)
    pos = np.concatenate([hand, obj_new[:, None, :]], axis=1)
    vel = np.concatenate([(hand - state.pos[:, :OBJECT_INDEX]) / dt[:, None], v_obj_new[:, None, :]], axis=1)
    vel[:, 0] = v_palm_new
    force = np.empty_like(pos)
    force[:, :OBJECT_INDEX] = f_palm[:, None, :]
    force[:, OBJECT_INDEX] = f_obj_total
    stored_force = np.empty_like(pos)
    stored_force[:, :OBJECT_INDEX] = -stored[:, None, :]
    stored_force[:, OBJECT_INDEX] = stored

    # 6. contacts of the new positions
    gap = contact.gaps(model, pos)
    collided = contact.contact_flags(model, gap)
    return State(
        t=state.t + model.dt,
        phase=phase,
        pos=pos,
        vel=vel,
        force=force,
        stored_force=stored_force,
        collided=collided,
        gap=gap,
        q=np.concatenate([palm_new, euler, finger_q], axis=1),
        rot=rot,
        local=local,
        done=fingers.joints_done(model, collided, finger_q),
        held=contact.held(collided),
        inst=~coupled,
        ground_on=ground_on,
        lift_start=lift_start,
        arm_target=arm_target,
    )
