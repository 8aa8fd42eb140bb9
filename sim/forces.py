"""Forces on the two dynamic particles, the palm and the object (the Force() of Algorithm 1).

The hand is weightless (the arm holds it); what moves the palm is the arm's force, one per phase:

- approach — the paper's dynamic motion along normalize(object − palm), as a velocity controller that
  never overshoots: desired speed ``min(approach_speed, 0.5 · gap_next / dt)`` where ``gap_next`` is the
  palm–object surface gap after this step's move (explicit Euler moves the palm by its *old* velocity),
  and ``F = m_h · (v_des − v) / dt``. The gap halves every step near the object; nothing penetrates.
  With ``rotation: aim`` the top speed is scaled by max(0, cos(aim error)): a palm that faces away
  from the object turns before it reaches (otherwise it could arrive back first). A pinch
  (``sim.grasp``) goes the same way to its stand-off point instead, short of the object.
- close — Algorithm 5's palm cancellation ``F = −m_h · v / dt``: the palm stops and stays.
- lift — ``hand.lift_force`` upward (the paper's handF). With ``lift_force: auto`` (:func:`auto_lift`)
  the arm does not know the mass: it ramps its upward force at ``AUTO_RAMP`` N/s from the weight it
  already carries (none: the hand is weightless) until the object rises with the hand, takes the force
  it took as the object's weight, and then adds what lifts hand and object at ``AUTO_ACCEL``; it never
  pushes more than ``hand.max_force`` (an object it cannot lift stays on the ground).
- carry / release — a bounded velocity controller toward ``arm_target`` (``hand.carry_to``, or where
  the lift ended: hover): desired speed ``min(carry_speed, distance / 0.1 s)``; when the object is held
  the controller moves the pair and supports the object's weight; ``|F| ≤ hand.lift_force``.

The object feels gravity and the ground while it would be below y = r after its next move.
``ground: support`` is a rigid floor (:func:`support_push`: the least upward force for which the next
move ends at or above y = r, the hand contact's cancellation applied to the floor), so an object of any
mass rests exactly on it and nothing bounces. ``ground: paper`` is the paper's spring (k = 1000 N/m,
damping c = 20 N·s/m), ``F_y = k·(r − y') − c·v_y'``, evaluated at the end of the step (y' after this
step's move, v_y' the velocity the step gives it): for this one stiff force the update is backward Euler
in the object's own height, ``F_y = (k·(r − y') − c·(v_y + g·dt)) / (1 + c·dt/m)`` (while held, m and
the other forces are those of the hand–object pair). Plain forward Euler has ω·dt ≈ 1 for a 0.1 kg
object, overshoots, lifts off the ground and bounces. Either push is clamped at 0 (the ground pushes,
never pulls). Coulomb friction ``μ·F_y`` (``ground_spring.friction``; 0 is the paper's frictionless
ground) acts against the horizontal velocity, never more than stops it within the step. In
``ground: paper`` the spring is off from the first hand contact, and while the palm touches the object
but the fingers are still closing, the palm holds it (:func:`palm_holds`, Algorithm 3's second branch;
a pinch, whose palm stops short, from its first fingertip contact).

Force transfer (Algorithm 3, made Newton-correct). While the object is held in lift, carry (not
release), hand and object move as one body without being attached: each keeps its own external force
(palm: the arm; object: gravity + ground), and the contact passes

    massAdjust  N = (m_o · F_palm − m_h · F_obj) / (m_h + m_o)

to the object (and −N to the palm), so both accelerate at (F_palm + F_obj)/(m_h + m_o). Because the
ground spring is one of the object's external forces *inside* this balance, it is counted once (the
paper counted it twice via inst and switched the ground off instead). ``inst``: on the first coupled
step both velocities are set to the common, momentum-weighted velocity by a force (the paper's one-loop
correction), so they move together from then on.

Each function is one scenario's: ``p`` is its ``Model.par`` record, vectors are (3,) arrays, and the
force is written into ``out``.
"""

from __future__ import annotations

import math

from .infra.jit import jit
from .names import OBJECT_INDEX

CARRY_TIME_CONSTANT = 0.1  # s, the carry controller's position time constant
AUTO_RAMP = 40.0  # N/s: how fast lift_force: auto raises its force (a 0.5 kg ball rises after ~0.12 s)
AUTO_ACCEL = 2.0  # m/s²: the acceleration lift_force: auto lifts at once the object rises
AUTO_RISE = 1e-3  # m/s: the object rises with the hand


@jit
def norm3(x, y, z):
    return math.sqrt(x * x + y * y + z * z)


@jit
def object_external(p, obj, vo, ground_on, coupled, lift_y, out):
    """Gravity, the ground's push and ground friction on the object (N) into ``out``.

    ``coupled``: the object is held, so the mass that moves with it is m_h + m_o (else m_o);
    ``lift_y``: the arm's upward force in the lift (0 in other phases), which also pushes that held
    body. Both enter the end-of-step velocity the ground acts on. ``ground: support`` is a rigid floor
    (:func:`support_push`), ``ground: paper`` the paper's spring (:func:`spring_push`).
    """
    dt = p.dt
    out[0], out[1], out[2] = 0.0, p.object_mass * p.gravity_y, 0.0
    if not ground_on:
        return
    m = p.palm_mass + p.object_mass if coupled else p.object_mass
    other = out[1] + (lift_y if coupled else 0.0)
    y_next = obj[1] + vo[1] * dt  # the height after this step's move (already fixed)
    push = (
        spring_push(p, y_next, vo[1], other, m)
        if p.ground_paper
        else support_push(p, y_next, vo[1], other, m)
    )
    if push > 0.0:
        out[1] += push
        speed = math.sqrt(vo[0] * vo[0] + vo[2] * vo[2])
        friction = min(p.ground_friction * push, m * speed / dt) / max(speed, 1e-12)
        out[0] -= friction * vo[0]
        out[2] -= friction * vo[2]


@jit
def spring_push(p, y_next, vy, other, m):
    """The paper's ground spring (N, ≥ 0) while the object is below y = r after this step's move:
    ``F = k·d' − c·v'`` with ``v' = v + (F_other + F)·dt/m``, solved for F (backward Euler in y)."""
    depth = p.object_radius - y_next
    if depth <= 0.0:
        return 0.0
    dt, c = p.dt, p.spring_damping
    return max((p.spring_k * depth - c * (vy + other * dt / m)) / (1.0 + c * dt / m), 0.0)


@jit
def support_push(p, y_next, vy, other, m):
    """A rigid floor (N, ≥ 0): the least upward force for which the object's next move ends at or
    above y = r, ``F = m·((r − y')/dt − v)/dt − F_other`` — the same unilateral cancellation the hand's
    contact uses (``sim.contact``). An object resting on it stays exactly at y = r, whatever its mass,
    and nothing bounces."""
    dt = p.dt
    return max(m * ((p.object_radius - y_next) / dt - vy) / dt - other, 0.0)


@jit
def floor_holds(p, obj, vo, f_total):
    """``ground: support`` against every push: the floor's further upward force (added to
    ``f_total``, the object's total force) for which the object's next move still ends at or above
    y = r, when the hand pushes it down (the floor's push of :func:`object_external` saw only
    gravity)."""
    y_next = obj[1] + vo[1] * p.dt
    f_total[1] += support_push(p, y_next, vo[1], f_total[1], p.object_mass)


@jit
def palm_holds(p, f_arm, f_obj, vp, vo, f_palm, f_obj_total, stored):
    """Algorithm 3's second branch (``ground: paper``): the palm has collided with the object but not
    every hand particle has yet (the fingers are closing), so the palm takes the object's force
    (``Fi = Fi − FJ``): the object moves with the palm instead of falling through the switched-off
    ground. The arm holds the palm (``f_palm`` = ``f_arm``); the object is given the force that brings
    it to the palm's next velocity (its external force cancelled), and that force is ``stored``."""
    dt, m_h, m_o = p.dt, p.palm_mass, p.object_mass
    for i in range(3):
        f_palm[i] = f_arm[i]
        v_palm_next = vp[i] + f_arm[i] * (dt / m_h)
        f_obj_total[i] = m_o * (v_palm_next - vo[i]) / dt
        stored[i] = f_obj_total[i] - f_obj[i]


@jit
def approach_force(p, forward, palm, vp, aim, goal, vo, out):
    """The arm pushing the palm toward the object without overshoot (N) into ``out``.

    ``goal``: where the palm's centre goes (the object for a power grasp, which stops the palm at its
    surface, ``p.reach[0]`` short of it; a pinch's stand-off point, reached exactly: ``sim.grasp``);
    ``aim``: the point the palm's forward axis ``forward`` should face. With ``rotation: aim`` the top
    speed is scaled by ``max(0, cos(aim error))``, so a palm facing away first turns, then reaches (it
    cannot arrive back first); ``rotation: paper`` moves at full speed whatever the palm faces, as the
    paper does. Both points move with the object's velocity ``vo``.
    """
    dt = p.dt
    for i in range(3):
        out[i] = (goal[i] + vo[i] * dt) - (palm[i] + vp[i] * dt)  # d, then the force
    dist = norm3(out[0], out[1], out[2])
    top = p.approach_speed
    if not p.rotation_paper:
        a0 = (aim[0] + vo[0] * dt) - (palm[0] + vp[0] * dt)
        a1 = (aim[1] + vo[1] * dt) - (palm[1] + vp[1] * dt)
        a2 = (aim[2] + vo[2] * dt) - (palm[2] + vp[2] * dt)
        facing = (forward[0] * a0 + forward[1] * a1 + forward[2] * a2) / max(norm3(a0, a1, a2), 1e-12)
        top = top * max(facing, 0.0)
    stop = 0.0 if p.pinch else p.reach[0]
    speed = min(top, 0.5 * max(dist - stop, 0.0) / dt)
    per = speed / max(dist, 1e-12)
    for i in range(3):
        out[i] = p.palm_mass * (out[i] * per - vp[i]) / dt


@jit
def stop_force(p, vp, out):
    """Algorithm 5's cancellation ``−m·v/dt``: the palm's velocity becomes 0 (N), into ``out``."""
    for i in range(3):
        out[i] = vp[i] * (-p.palm_mass / p.dt)


@jit
def lift_force(p, force, out):
    """The arm's lift force along +y (N), ``hand.lift_force`` (or ``auto_lift``'s), into ``out``."""
    out[0], out[1], out[2] = 0.0, force, 0.0


@jit
def auto_lift(p, previous, lifted_off, vo_y):
    """``lift_force: auto``: the arm's upward force this step (N) from its force ``previous`` and
    whether the object had ``lifted_off``; returns (force, lifted_off). Ramping, the force rises by
    ``AUTO_RAMP·dt`` a step until the object moves up (``vo_y`` > AUTO_RISE); that force is then the
    object's weight as the arm feels it, ``m_est = F / g``, and the arm pushes ``F + (m_h + m_est)·
    AUTO_ACCEL``. Never above ``hand.max_force`` (``p.lift_force`` with auto)."""
    if lifted_off:
        return previous, True
    if vo_y > AUTO_RISE:
        g = max(-p.gravity_y, 1e-12)
        lift = previous + (p.palm_mass + previous / g) * AUTO_ACCEL
        return min(lift, p.lift_force), True
    return min(previous + AUTO_RAMP * p.dt, p.lift_force), False


@jit
def carry_force(p, target, palm, vp, held, f_obj, out):
    """The arm carrying (or holding) the palm at ``target`` (N) into ``out``, capped at
    ``hand.lift_force``. When ``held`` the controlled mass is m_h + m_o and the object's external force
    ``f_obj`` is compensated."""
    dt = p.dt
    for i in range(3):
        out[i] = target[i] - (palm[i] + vp[i] * dt)  # e, then the velocity, then the force
    dist = norm3(out[0], out[1], out[2])
    per = min(p.carry_speed, dist / CARRY_TIME_CONSTANT) / max(dist, 1e-12)
    for i in range(3):
        out[i] = out[i] * per
    _arm_force(p, vp, held, f_obj, out)


@jit
def follow_force(p, target, previous, palm, vp, held, f_obj, out):
    """The arm following a recorded palm (N) into ``out``: the recording's own velocity
    (``target − previous``)/dt (none while ``previous`` is nan) plus the carry controller's correction
    ``e / CARRY_TIME_CONSTANT``, at most ``motion.max_speed``; then as :func:`carry_force`."""
    dt = p.dt
    fresh = math.isnan(previous[0])
    for i in range(3):
        ahead = 0.0 if fresh else (target[i] - previous[i]) / dt
        out[i] = ahead + (target[i] - (palm[i] + vp[i] * dt)) / CARRY_TIME_CONSTANT
    speed = norm3(out[0], out[1], out[2])
    scale = min(1.0, p.track_speed / max(speed, 1e-12))
    for i in range(3):
        out[i] = out[i] * scale
    _arm_force(p, vp, held, f_obj, out)


@jit
def _arm_force(p, vp, held, f_obj, out):
    """The force that gives the palm the velocity in ``out`` after this step (N, into ``out``), capped
    at ``hand.lift_force``; when ``held`` for m_h + m_o with the object's external force compensated."""
    dt = p.dt
    m = p.palm_mass + p.object_mass if held else p.palm_mass
    for i in range(3):
        out[i] = m * (out[i] - vp[i]) / dt
        if held:
            out[i] -= f_obj[i]
    cap = min(1.0, p.lift_force / max(norm3(out[0], out[1], out[2]), 1e-12))
    for i in range(3):
        out[i] *= cap


@jit(inline=True)
def normal_and_next_gap(p, pos, gap, i, vp, vo):
    """The unit normal from hand sphere ``i`` to the object (``pos``: (16, 3)) and the sphere's gap
    after this step's move (already fixed: each body moves by its current velocity, the hand spheres
    with the palm's ``vp``, the object with ``vo``)."""
    n0 = pos[OBJECT_INDEX, 0] - pos[i, 0]
    n1 = pos[OBJECT_INDEX, 1] - pos[i, 1]
    n2 = pos[OBJECT_INDEX, 2] - pos[i, 2]
    length = max(norm3(n0, n1, n2), 1e-12)
    n0, n1, n2 = n0 / length, n1 / length, n2 / length
    closing = (vo[0] - vp[0]) * n0 + (vo[1] - vp[1]) * n1 + (vo[2] - vp[2]) * n2
    return n0, n1, n2, gap[i] + closing * p.dt


@jit
def hand_stop(p, pos, gap, vp, vo, f_arm):
    """Algorithm 5's palm cancellation for a hand the arm moves freely (a recording): the part of the
    arm's force ``f_arm`` that would drive a hand sphere into the object faster than its gap closes is
    removed, so the arm cannot push the hand through the object. The spheres move with the palm (the
    fingers' own turns stop at the surface in ``sim.fingers``). Sphere by sphere (each sees the palm
    velocity the previous ones left), so spheres with the same normal do not cancel it twice.
    ``pos``: (16, 3); ``gap``: (15,) this state's."""
    dt, m_h = p.dt, p.palm_mass
    for i in range(gap.shape[0]):
        n0, n1, n2, gap_next = normal_and_next_gap(p, pos, gap, i, vp, vo)
        u = (vp[0] + f_arm[0] * dt / m_h - vo[0]) * n0
        u += (vp[1] + f_arm[1] * dt / m_h - vo[1]) * n1
        u += (vp[2] + f_arm[2] * dt / m_h - vo[2]) * n2
        over = u - max(gap_next, 0.0) / dt  # approach speed the gap cannot take
        if over > 0.0:
            f_arm[0] -= m_h * over * n0 / dt
            f_arm[1] -= m_h * over * n1 / dt
            f_arm[2] -= m_h * over * n2 / dt


@jit
def transfer(p, f_arm, f_obj, vp, vo, first, f_palm, f_obj_total, stored):
    """Algorithm 3 for a held object: the total forces on palm and object and the transferred force
    (massAdjust N, given to the object; −N to the palm) into ``f_palm``, ``f_obj_total``, ``stored``.
    ``first`` (the paper's ``inst``): the first coupled step, which also equalises the velocities."""
    dt, m_h, m_o = p.dt, p.palm_mass, p.object_mass
    m_t = m_h + m_o
    for i in range(3):
        mass_adjust = (m_o * f_arm[i] - m_h * f_obj[i]) / m_t
        f_palm[i] = f_arm[i] - mass_adjust
        f_obj_total[i] = f_obj[i] + mass_adjust
        stored[i] = mass_adjust
        if first:
            v_common = (m_h * vp[i] + m_o * vo[i]) / m_t
            f_palm[i] += m_h * (v_common - vp[i]) / dt
            f_obj_total[i] += m_o * (v_common - vo[i]) / dt
