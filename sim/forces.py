"""Forces on the two dynamic particles, the palm and the object (the Force() of Algorithm 1).

The hand is weightless (the arm holds it); what moves the palm is the arm's force, one per phase:

- approach — the paper's dynamic motion along normalize(object − palm), as a velocity controller that
  never overshoots: desired speed ``min(approach_speed, 0.5 · gap_next / dt)`` where ``gap_next`` is the
  palm–object surface gap after this step's move (explicit Euler moves the palm by its *old* velocity),
  and ``F = m_h · (v_des − v) / dt``. The gap halves every step near the object; nothing penetrates.
  With ``rotation: aim`` the top speed is scaled by max(0, cos(aim error)): a palm that faces away
  from the object turns before it reaches (otherwise it could arrive back first).
- close — Algorithm 5's palm cancellation ``F = −m_h · v / dt``: the palm stops and stays.
- lift — ``hand.lift_force`` upward (the paper's handF).
- carry / release — a bounded velocity controller toward ``arm_target`` (``hand.carry_to``, or where
  the lift ended: hover): desired speed ``min(carry_speed, distance / 0.1 s)``; when the object is held
  the controller moves the pair and supports the object's weight; ``|F| ≤ hand.lift_force``.

The object feels gravity and the paper's ground spring (k = 1000 N/m, damping c = 20 N·s/m) while
it is below y = r, ``F_y = k·(r − y') − c·v_y'``, evaluated at the end of the step (y' after this step's
move, v_y' the velocity the step gives it): for this one stiff force the update is backward Euler in
the object's own height, ``F_y = (k·(r − y') − c·(v_y + g·dt)) / (1 + c·dt/m)`` (while held, m and
the other forces are those of the hand–object pair, so its equilibrium is k·depth = weight − lift).
Plain forward Euler has ω·dt ≈ 1 for a 0.1 kg object, overshoots, lifts off the ground and bounces
(or diverges just above the mass sim.scenario accepts); evaluated this way the contact is stable and
settles for any mass.
The force is clamped at 0 (the ground pushes, never pulls). Coulomb friction ``μ·F_y``
(``ground_spring.friction``; 0 is the paper's frictionless ground) acts against the horizontal
velocity, never more than stops it within the step.

Force transfer (Algorithm 3, made Newton-correct). While the object is held in lift, carry (not
release), hand and object move as one body without being attached: each keeps its own external force
(palm: the arm; object: gravity + ground), and the contact passes

    massAdjust  N = (m_o · F_palm − m_h · F_obj) / (m_h + m_o)

to the object (and −N to the palm), so both accelerate at (F_palm + F_obj)/(m_h + m_o). Because the
ground spring is one of the object's external forces *inside* this balance, it is counted once (the
paper counted it twice via inst and switched the ground off instead). ``inst``: on the first coupled
step both velocities are set to the common, momentum-weighted velocity by a force (the paper's one-loop
correction), so they move together from then on.

Vectors are component-first ``(3, B)`` arrays (rows x, y, z), the layout the step works in.
"""

from __future__ import annotations

import numpy as np

CARRY_TIME_CONSTANT = 0.1  # s, the carry controller's position time constant


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt((v * v).sum(axis=0))


def object_external(
    model,
    obj: np.ndarray,
    v_obj: np.ndarray,
    ground_on: np.ndarray,
    *,
    coupled: np.ndarray | None = None,
    lifting: np.ndarray | None = None,
) -> np.ndarray:
    """Gravity, the ground spring and ground friction on the object, ``(3, B)`` N (see the module doc).

    ``coupled`` (B,) bool: the object is held, so the mass that moves with it is m_h + m_o (else
    m_o); ``lifting`` (B,) bool: the phase is lift, so the arm's lift force also pushes that held
    body. Both only enter the end-of-step velocity the spring's damping acts on; default: the object
    alone.
    """
    force = model.weight_c.copy()
    dt = model.dt
    depth = model.object_radius - (obj[1] + v_obj[1] * dt)  # below the ground after this step's move
    touching = ground_on & (depth > 0.0)
    if touching.tobytes().count(1):
        if coupled is None:
            m, other = model.object_mass, force[1]
        else:
            m = np.where(coupled, model.total_mass, model.object_mass)
            if lifting is None:
                other = force[1] + np.zeros(model.batch)
            else:
                other = force[1] + np.where(coupled & lifting, model.lift_force, 0.0)
        # F = k·d' − c·v' with v' = v + (F_other + F)·dt/m, solved for F (backward Euler in y)
        damping = model.spring_damping
        spring = (model.spring_k * depth - damping * (v_obj[1] + other * dt / m)) / (1.0 + damping * dt / m)
        spring = np.maximum(spring, 0.0) * touching
        force[1] += spring
        vx, vz = v_obj[0], v_obj[2]
        speed = np.sqrt(vx * vx + vz * vz)
        friction = np.minimum(model.ground_friction * spring, m * speed / dt)
        friction /= np.maximum(speed, 1e-12)
        force[0] -= friction * vx
        force[2] -= friction * vz
    return force


def approach_force(
    model, palm: np.ndarray, v_palm: np.ndarray, obj: np.ndarray, v_obj: np.ndarray, forward: np.ndarray
) -> np.ndarray:
    """The arm pushing the palm toward the object without overshoot, ``(3, B)`` N.

    ``forward``: ``(3, B)`` the palm's forward axis. With ``rotation: aim`` the top speed is scaled by
    ``max(0, cos(aim error))``, so a palm facing away first turns, then reaches (it cannot arrive
    back first); ``rotation: paper`` moves at full speed whatever the palm faces, as the paper does.
    """
    dt = model.dt
    d = (obj + v_obj * dt) - (palm + v_palm * dt)
    dist = _norm(d)
    gap = dist - model.reach[:, 0]
    top = model.approach_speed
    if not model.all_paper_rotation:
        facing = (forward * d).sum(axis=0) / np.maximum(dist, 1e-12)
        top = np.where(model.rotation_paper, top, top * np.maximum(facing, 0.0))
    speed = np.minimum(top, 0.5 * np.maximum(gap, 0.0) / dt)
    return model.palm_mass * (d * (speed / np.maximum(dist, 1e-12)) - v_palm) / dt


def stop_force(model, v_palm: np.ndarray) -> np.ndarray:
    """Algorithm 5's cancellation ``−m·v/dt``: the palm's velocity becomes 0, ``(3, B)`` N."""
    return v_palm * (-model.palm_mass / model.dt)


def lift_force(model) -> np.ndarray:
    """The arm's lift force, ``hand.lift_force`` along +y, ``(3, B)`` N."""
    out = np.zeros((3, model.batch))
    out[1] = model.lift_force
    return out


def carry_force(
    model,
    palm: np.ndarray,
    v_palm: np.ndarray,
    target: np.ndarray,
    held: np.ndarray,
    obj_external: np.ndarray,
    *,
    all_held: bool = False,
) -> np.ndarray:
    """The arm carrying (or holding) the palm at ``target`` (``(3, B)``), ``(3, B)`` N, capped at
    ``hand.lift_force``. When ``held`` the controlled mass is m_h + m_o and the object's external force
    is compensated (``all_held``: every scenario is, which skips the selects)."""
    dt = model.dt
    e = target - (palm + v_palm * dt)
    dist = _norm(e)
    speed = np.minimum(model.carry_speed, dist / CARRY_TIME_CONSTANT)
    v_des = e * (speed / np.maximum(dist, 1e-12))
    if all_held:
        force = model.total_mass * (v_des - v_palm) / dt - obj_external
    else:
        mass = np.where(held, model.total_mass, model.palm_mass)
        force = mass * (v_des - v_palm) / dt - np.where(held, obj_external, 0.0)
    return force * np.minimum(1.0, model.lift_force / np.maximum(_norm(force), 1e-12))


def transfer(
    model,
    f_palm: np.ndarray,
    f_obj: np.ndarray,
    v_palm: np.ndarray,
    v_obj: np.ndarray,
    coupled: np.ndarray,
    inst: np.ndarray,
    *,
    all_coupled: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 3: total forces on palm and object and the transferred force, each ``(3, B)`` N.

    ``f_palm``, ``f_obj``: external forces; ``coupled``: ``(B,)`` the object is held (one body);
    ``inst``: ``(B,)`` first coupled step (equalise velocities); ``all_coupled``: every scenario is
    (skips the selects). Where not coupled the forces pass through unchanged and the transferred force
    is 0.
    """
    m_h, m_o, total = model.palm_mass, model.object_mass, model.total_mass
    mass_adjust = (m_o * f_palm - m_h * f_obj) / total
    if not all_coupled:
        mass_adjust *= coupled
    f_palm = f_palm - mass_adjust
    f_obj = f_obj + mass_adjust
    first = coupled & inst
    if first.tobytes().count(1):
        v_common = (m_h * v_palm + m_o * v_obj) / total
        f_palm = f_palm + (m_h * (v_common - v_palm) / model.dt) * first
        f_obj = f_obj + (m_o * (v_common - v_obj) / model.dt) * first
    return f_palm, f_obj, mass_adjust
