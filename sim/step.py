"""One simulation step: ``step(model, state) -> state`` (pure), and the per-scenario step it runs.

:func:`scenario_step` is the paper's Algorithm 1 for one scenario, with Algorithms 2–5 in their places
(the way brax's ``pipeline.step`` chains its stages):

1. **Phases** advance from the state's own flags (``sim.phases``).
2. **Forces** (pass 1), all from the current state: the arm's force on the palm for its phase, gravity
   and the ground spring on the object, the collision cancellation (Algorithm 5) and the force
   transfer (Algorithm 3) — ``sim.forces`` and ``sim.contact``.
3. **Integration** (pass 2), explicit forward Euler for the dynamic particles, palm and object
   (``sim.integrate``): new positions from the *old* velocities.
4. **Kinematic motion** at the new positions: the palm turns toward the object while approaching
   (``sim.aim``); finger joints close with in-step contact (``sim.fingers``) or open in release.
5. **Forward kinematics** (Algorithm 2) places the 14 phalanges from the palm (``sim.kinematics``);
   their velocities are the position change over dt and their force/stored force are the palm's (the
   paper: "the force of the palm particle"). While no joint moves, the chain's end effectors in the
   palm frame are reused and the hand is translated with the palm.
6. **Contacts** of the new positions (gaps and contact flags) are stored in the new state.

With a recording (``p.motion``, ``sim.motion.source``) the planner's parts are replaced, and nothing
else is: the phases are derived from contact and the palm's motion (``phases.advance_motion``); the arm
follows the recorded palm with the carry controller (``forces.follow_force``), and the hand's spheres
stop at the object (``forces.hand_stop``); the palm turns toward the recorded orientation
(``aim.track_step``) and each finger joint toward its recorded angle with the closing code's in-step
contact (``fingers.track_fingers``). The force transfer, the contact cancellation and the integration are the
same code.

Everything here is compiled (``sim.infra.jit``); ``step`` enters compiled code once per call, and
``sim.run`` runs whole trajectories without leaving it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import aim, contact, fingers, forces, grasp, integrate, phases
from .infra.jit import copy1, copy2, fill1, jit
from .kinematics import CHAIN_ROWS, FINGER_Q0, euler_into, euler_of, finger_local, to_world
from .names import OBJECT_INDEX
from .sensed import Sensed, add_touches, as_sensed, hold_joints
from .state import APPROACH, CARRY, CLOSE, LIFT, N_HAND, RELEASE, State, as_state, new_state


class Scratch(NamedTuple):
    """One scenario's working vectors during a step (allocated once per batch)."""

    palm: np.ndarray  # (3,) m, this state's palm and object positions and velocities
    obj: np.ndarray
    vp: np.ndarray
    vo: np.ndarray
    palm_new: np.ndarray  # (3,) after the Euler pass
    obj_new: np.ndarray
    vp_new: np.ndarray
    vo_new: np.ndarray
    f_obj: np.ndarray  # (3,) N, the object's external force (gravity, ground)
    f_arm: np.ndarray  # (3,) N, the arm's force on the palm
    f_palm: np.ndarray  # (3,) N, the totals after the transfer / contact
    f_obj_total: np.ndarray
    stored: np.ndarray  # (3,) N, given to the object by the hand
    obj_local: np.ndarray  # (3,) m, the object in the palm frame
    euler: np.ndarray  # (3,) rad, the palm's Euler angles
    aim_at: np.ndarray  # (3,) m, where the approach aims the palm's forward axis (sim.grasp)
    goal: np.ndarray  # (3,) m, where the approach takes the palm's centre
    rot: np.ndarray  # (3, 3)
    finger_q: np.ndarray  # (19,) rad, the new finger joints
    done: np.ndarray  # (3, 5) bool, finger joints that have finished closing
    chain: np.ndarray  # (CHAIN_ROWS, 3), the finger chain's scratch


def new_scratch() -> Scratch:
    vectors = [np.zeros(3) for _ in range(17)]
    return Scratch(
        *vectors, np.zeros((3, 3)), np.zeros(19), np.zeros((3, 5), dtype=np.bool_), np.zeros((CHAIN_ROWS, 3))
    )


@jit(inline=True)
def scenario_step(p, s, n, b, w, m, z):
    """Advance scenario ``b`` (record ``p``) by its dt: state ``s`` -> state ``n`` (the paper's
    Algorithm 1); ``w``: a Scratch; ``m`` (25,): the recorded pose to follow (read when ``p.motion``),
    or None for a batch without recordings: numba then compiles the step without the recording's
    branches (``m is not None`` is decided when it compiles), which keeps the first compile of a
    planned run as short as it was. ``z``: what the physical hand senses (``sim.sensed.Sensed``, row
    ``b``), or None, likewise compiled out."""
    for i in range(3):
        w.palm[i], w.obj[i] = s.pos[b, 0, i], s.pos[b, OBJECT_INDEX, i]
        w.vp[i], w.vo[i] = s.vel[b, 0, i], s.vel[b, OBJECT_INDEX, i]
    # 1. phases, from this state's flags
    if m is not None and p.motion:
        ph, closing = phases.advance_motion(p, s, n, b, w.palm, w.vp, m), False
    else:
        ph, closing = phases.advance(p, s, n, b, w.palm, w.done)
    # 2. forces (pass 1), all from the current state
    coupled = _forces(p, s, n, b, ph, w, m)
    # 3. explicit Euler (pass 2): new velocities from the forces, new positions from the old velocities
    integrate.euler_pass(w.palm, w.vp, w.f_palm, p.palm_mass, p.dt, w.palm_new, w.vp_new)
    integrate.euler_pass(w.obj, w.vo, w.f_obj_total, p.object_mass, p.dt, w.obj_new, w.vo_new)
    # 4. kinematic motion: palm rotation (approach), finger joints (close / release)
    if m is not None and p.motion:
        moved = _tracked_motion(p, s, n, b, m, w)
    else:
        moved = _kinematic_motion(p, s, n, b, ph, closing, w)
    if z is not None and ph != RELEASE and hold_joints(p, z.q[b], w.finger_q):
        finger_local(p, w.finger_q, n.local[b], w.chain)  # the physical hand holds these joints
        moved = True
    # 5. forward kinematics (Algorithm 2) of the phalanges, velocities and forces of every particle
    _place(p, s, n, b, moved, w)
    # 6. contacts of the new positions; the state's remaining fields
    contact.contacts(p, n.pos[b], n.gap[b], n.collided[b])
    if z is not None and ph != RELEASE:
        add_touches(z.touch[b], n.collided[b])
    n.t[b] = s.t[b] + p.dt
    n.phase[b] = ph
    n.inst[b] = not coupled
    copy1(n.q[b, 0:3], w.palm_new)
    copy1(n.q[b, 3:FINGER_Q0], w.euler)
    copy1(n.q[b, FINGER_Q0:], w.finger_q)


@jit(inline=True)
def _forces(p, s, n, b, ph, w, m):
    """Pass 1: the arm's force for the phase, the object's external force, then either the force
    transfer (held in lift/carry) or the contact cancellation. Returns whether the pair is coupled."""
    ground_on = s.ground_on[b] and not (p.ground_paper and s.collided[b, OBJECT_INDEX])
    n.ground_on[b] = ground_on
    coupled = contact.held(s.collided[b]) and (ph == LIFT or ph == CARRY)
    # (each branch on a recording tests ``m is not None`` itself: that literal test is what numba
    # decides when it compiles; a flag computed from it would leave the branch compiled in)
    tracked = m is not None and p.motion
    n.arm_force[b], n.lifted_off[b] = s.arm_force[b], s.lifted_off[b]
    lift_y = 0.0  # the arm's upward force in the lift, which the ground's push must count
    if ph == LIFT and not tracked:
        if p.lift_auto:
            n.arm_force[b], n.lifted_off[b] = forces.auto_lift(p, s.arm_force[b], s.lifted_off[b], w.vo[1])
            lift_y = n.arm_force[b]
        else:
            lift_y = p.lift_force
    forces.object_external(p, w.obj, w.vo, ground_on, coupled, lift_y, w.f_obj)
    if m is not None and p.motion:
        # the arm follows the recorded palm (n.arm_target), its spheres stopped at the object
        forces.follow_force(p, n.arm_target[b], s.arm_target[b], w.palm, w.vp, coupled, w.f_obj, w.f_arm)
        if not coupled:
            forces.hand_stop(p, s.pos[b], s.gap[b], w.vp, w.vo, w.f_arm)
    elif ph == APPROACH:
        grasp.approach_points(p, s.rot[b], w.obj, w.aim_at, w.goal)
        forces.approach_force(p, s.rot[b, :, 2], w.palm, w.vp, w.aim_at, w.goal, w.vo, w.f_arm)
    elif ph == CLOSE:
        forces.stop_force(p, w.vp, w.f_arm)
    elif ph == LIFT:
        forces.lift_force(p, lift_y, w.f_arm)
    else:  # carry, release
        forces.carry_force(p, n.arm_target[b], w.palm, w.vp, coupled, w.f_obj, w.f_arm)
    if coupled:
        forces.transfer(p, w.f_arm, w.f_obj, w.vp, w.vo, s.inst[b], w.f_palm, w.f_obj_total, w.stored)
    elif ph == CLOSE and p.ground_paper and (s.collided[b, 0] or (p.pinch and s.collided[b, OBJECT_INDEX])):
        # Algorithm 3's second branch; a pinch's palm never touches: its first fingertip contact does
        forces.palm_holds(p, w.f_arm, w.f_obj, w.vp, w.vo, w.f_palm, w.f_obj_total, w.stored)
    else:
        copy1(w.f_palm, w.f_arm)
        copy1(w.f_obj_total, w.f_obj)
        fill1(w.stored, 0.0)
        if contact.may_reach(p, w.vp, w.vo, s.gap[b]):
            contact.cancel_into_hand(p, s.pos[b], s.gap[b], w.vp, w.vo, w.f_palm, w.f_obj_total, w.stored)
            if ground_on and not p.ground_paper:  # the floor holds against the hand's push too
                forces.floor_holds(p, w.obj, w.vo, w.f_obj_total)
    return coupled


@jit(inline=True)
def _kinematic_motion(p, s, n, b, ph, closing, w):
    """The palm's turn (approach) and the finger joints (close, release), at the new positions, into
    ``n.rot``, ``n.local``, ``w.euler`` and ``w.finger_q``. Returns whether the chain must be placed
    anew (the palm turned or a joint moved)."""
    copy2(n.rot[b], s.rot[b])
    copy2(n.local[b], s.local[b])
    copy1(w.euler, s.q[b, 3:FINGER_Q0])
    fq = s.q[b, FINGER_Q0:]
    copy1(w.finger_q, fq)
    moved = False
    if ph == APPROACH:
        grasp.approach_points(p, n.rot[b], w.obj_new, w.aim_at, w.goal)
    if ph == APPROACH and p.rotation_paper:
        euler_into(p.start_euler[0], p.start_euler[1], p.start_euler[2], w.rot)
        moved = aim.paper_step(w.euler, w.rot[:, 2], w.palm_new, w.aim_at, p.aim_rate * p.dt, n.rot[b])
    elif ph == APPROACH:
        moved = aim.aim_step(n.rot[b], w.palm_new, w.aim_at, p.aim_rate * p.dt)
        if moved:
            euler_of(n.rot[b], w.euler)
    if closing:
        _object_in_palm(n.rot[b], w)
        fingers.close_fingers(p, fq, w.done, w.obj_local, w.finger_q, n.local[b], w.chain)
        flexed = False
        for j in range(fq.shape[0]):
            flexed = flexed or w.finger_q[j] != fq[j]
        if flexed:
            moved = True
        else:
            copy2(n.local[b], s.local[b])
    elif ph == RELEASE and fingers.open_fingers(p, fq, w.finger_q):
        moved = True
        finger_local(p, w.finger_q, n.local[b], w.chain)
    return moved


@jit  # not inlined: a recording's branch would add its compile time to every call site of the step
def _tracked_motion(p, s, n, b, m, w):
    """With a recording: the palm turns toward its recorded orientation and every finger joint toward
    its recorded angle, each at its bounded rate, the fingers stopping on the object. A turn that would
    take a hand sphere deeper into the object is not made (the palm has no contact of its own to stop a
    turn: a hand holding the object keeps its orientation). Returns whether the chain must be placed
    anew."""
    copy2(n.rot[b], s.rot[b])
    copy1(w.euler, s.q[b, 3:FINGER_Q0])
    euler_into(m[3], m[4], m[5], w.rot)
    turned = aim.track_step(n.rot[b], w.rot, p.aim_rate * p.dt)
    fq, goal = s.q[b, FINGER_Q0:], m[FINGER_Q0:]
    _object_in_palm(n.rot[b], w)
    flexed = fingers.track_fingers(
        p, fq, goal, w.obj_local, s.gap[b], w.finger_q, n.local[b], w.chain, w.done
    )
    if turned and contact.deeper(p, n.local[b], w.obj_local, s.gap[b]):
        turned = False
        copy2(n.rot[b], s.rot[b])
        _object_in_palm(n.rot[b], w)
        flexed = fingers.track_fingers(
            p, fq, goal, w.obj_local, s.gap[b], w.finger_q, n.local[b], w.chain, w.done
        )
    if turned:
        euler_of(n.rot[b], w.euler)
    if not flexed:
        copy2(n.local[b], s.local[b])
    return turned or flexed


@jit(inline=True)
def _object_in_palm(r, w):
    """The object's new position in the palm frame ``r``, Rᵀ (o − p), into ``w.obj_local``."""
    for j in range(3):
        w.obj_local[j] = (
            (w.obj_new[0] - w.palm_new[0]) * r[0, j]
            + (w.obj_new[1] - w.palm_new[1]) * r[1, j]
            + (w.obj_new[2] - w.palm_new[2]) * r[2, j]
        )


@jit(inline=True)
def _place(p, s, n, b, moved, w):
    """Algorithm 2 (or the hand's translation with the palm), then every particle's velocity, force and
    transferred force."""
    if moved:
        to_world(w.palm_new, n.rot[b], n.local[b], n.pos[b])
    else:
        for i in range(N_HAND):
            for d in range(3):
                n.pos[b, i, d] = s.pos[b, i, d] + (w.palm_new[d] - w.palm[d])
    copy1(n.pos[b, OBJECT_INDEX], w.obj_new)
    inv_dt = 1.0 / p.dt
    for i in range(N_HAND + 1):
        for d in range(3):
            n.vel[b, i, d] = (n.pos[b, i, d] - s.pos[b, i, d]) * inv_dt
            n.force[b, i, d] = w.f_palm[d]
            n.stored_force[b, i, d] = -w.stored[d]
    copy1(n.vel[b, 0], w.vp_new)
    copy1(n.vel[b, OBJECT_INDEX], w.vo_new)
    copy1(n.force[b, OBJECT_INDEX], w.f_obj_total)
    copy1(n.stored_force[b, OBJECT_INDEX], w.stored)


@jit
def step_batch(par, s, n, w, motion, sensed):
    """Every scenario of the batch: state ``s`` -> state ``n``; ``motion`` (B, 25): the recorded
    poses, or None (no recordings); ``sensed``: a ``sim.sensed.Sensed`` or None."""
    for b in range(par.shape[0]):
        if motion is None:
            scenario_step(par[b], s, n, b, w, None, sensed)
        else:
            scenario_step(par[b], s, n, b, w, motion[b], sensed)


def step(model, state: State, motion: np.ndarray | None = None, sensed: Sensed | None = None) -> State:
    """Advance every scenario of the batch by its dt. Pure: ``state`` is not modified. ``motion``
    ``(B, 25)``: the pose each scenario with a recording follows in this step (default: the model's
    recording at this state's step); ``sensed``: what the physical hand senses (``sim.sensed``)."""
    if motion is None:
        motion = motion_row(model, state)
    if motion is not None:
        motion = np.ascontiguousarray(motion, dtype=float)
    if sensed is not None:
        sensed = as_sensed(sensed, model.batch)
    new = new_state(model.batch)
    step_batch(model.par, as_state(state), new, new_scratch(), motion, sensed)
    return new


def motion_row(model, state: State) -> np.ndarray | None:
    """``(B, 25)``: each scenario's recorded pose for the step after ``state`` (None: no recordings)."""
    if model.motion is None:
        return None
    k = np.clip(np.rint(state.t / model.dt).astype(int), 0, model.motion.shape[0] - 1)
    return model.motion[k, np.arange(model.batch)]
