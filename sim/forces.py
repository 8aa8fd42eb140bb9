"""Forces on the two dynamic particles, the palm and the object (the Force() of Algorithm 1).

The hand is weightless (the arm holds it); what moves the palm is the arm's force, one per phase:

- approach — the paper's dynamic motion along normalize(object − palm), as a velocity controller that
  never overshoots: desired speed ``min(approach_speed, 0.5 · gap_next / dt)`` where ``gap_next`` is the
  palm–object surface gap after this step's move (explicit Euler moves the palm by its *old* velocity),
  and ``F = m_h · (v_des − v) / dt``. The gap halves every step near the object; nothing penetrates.
- close — Algorithm 5's palm cancellation ``F = −m_h · v / dt``: the palm stops and stays.
- lift — ``hand.lift_force`` upward (the paper's handF).
- carry / release — a bounded velocity controller toward ``arm_target`` (``hand.carry_to``, or where
  the lift ended: hover): desired speed ``min(carry_speed, distance / 0.1 s)``; when the object is held
  the controller moves the pair and supports the object's weight; ``|F| ≤ hand.lift_force``.

The object feels gravity and the ground spring ``F_y = k·(r − y) − c·v_y`` while ``y < r`` (the
paper's k = 1000 N/m, damping 20 N·s/m), clamped at 0 so the ground pushes but never pulls, plus
Coulomb friction against its horizontal velocity, ``μ·F_y`` (``ground_spring.friction``; 0 is the
paper's frictionless ground), never more than stops it within the step.

Force transfer (Algorithm 3, made Newton-correct). While the object is held in lift, carry (not
release), hand and object move as one body without being attached: each keeps its own external force
(palm: the arm; object: gravity + ground), and the contact passes

    massAdjust  N = (m_o · F_palm − m_h · F_obj) / (m_h + m_o)

to the object (and −N to the palm), so both accelerate at (F_palm + F_obj)/(m_h + m_o). Because the
ground spring is one of the object's external forces *inside* this balance, it is counted once (the
paper counted it twice via inst and switched the ground off instead). ``inst``: on the first coupled
step both velocities are set to the common, momentum-weighted velocity by a force (the paper's one-loop
correction), so they move together from then on.
"""

from __future__ import annotations

import numpy as np

from .names import OBJECT_INDEX

CARRY_TIME_CONSTANT = 0.1  # s, the carry controller's position time constant


def object_external(model, obj_pos: np.ndarray, obj_vel: np.ndarray, ground_on: np.ndarray) -> np.ndarray:
    """Gravity, the ground spring and ground friction on the object, ``(B, 3)`` N."""
    m = model.mass[:, OBJECT_INDEX]
    force = model.gravity * m[:, None]
    depth = model.radius[:, OBJECT_INDEX] - obj_pos[:, 1]
    spring = np.maximum(model.spring_k * depth - model.spring_damping * obj_vel[:, 1], 0.0)
    normal = np.where(ground_on & (depth > 0.0), spring, 0.0)
    force[:, 1] += normal
    vx, vz = obj_vel[:, 0], obj_vel[:, 2]
    speed = np.sqrt(vx * vx + vz * vz)
    friction = np.minimum(model.ground_friction * normal, m * speed / model.dt) / np.maximum(speed, 1e-12)
    force[:, 0] -= friction * vx
    force[:, 2] -= friction * vz
    return force


def approach_force(
    model, palm: np.ndarray, palm_vel: np.ndarray, obj: np.ndarray, obj_vel: np.ndarray
) -> np.ndarray:
    """The arm pushing the palm toward the object without overshoot, ``(B, 3)`` N."""
    dt = model.dt[:, None]
    d = (obj + obj_vel * dt) - (palm + palm_vel * dt)
    dist = np.sqrt((d * d).sum(axis=-1))
    gap = dist - model.radius[:, 0] - model.radius[:, OBJECT_INDEX]
    speed = np.minimum(model.approach_speed, 0.5 * np.maximum(gap, 0.0) / model.dt)
    v_des = d * (speed / np.maximum(dist, 1e-12))[:, None]
    return model.mass[:, 0, None] * (v_des - palm_vel) / dt


def stop_force(model, palm_vel: np.ndarray) -> np.ndarray:
    """Algorithm 5's cancellation ``−m·v/dt``: the palm's velocity becomes 0, ``(B, 3)`` N."""
    return -model.mass[:, 0, None] * palm_vel / model.dt[:, None]


def lift_force(model) -> np.ndarray:
    """The arm's lift force, ``hand.lift_force`` along +y, ``(B, 3)`` N."""
    out = np.zeros((model.batch, 3))
    out[:, 1] = model.lift_force
    return out


def carry_force(
    model,
    palm: np.ndarray,
    palm_vel: np.ndarray,
    target: np.ndarray,
    held: np.ndarray,
    obj_external: np.ndarray,
) -> np.ndarray:
    """The arm carrying (or holding) the palm at ``target``, ``(B, 3)`` N, capped at ``hand.lift_force``.

    When ``held`` the controlled mass is m_h + m_o and the object's external force is compensated.
    """
    dt = model.dt[:, None]
    e = target - (palm + palm_vel * dt)
    dist = np.sqrt((e * e).sum(axis=-1))
    speed = np.minimum(model.carry_speed, dist / CARRY_TIME_CONSTANT)
    v_des = e * (speed / np.maximum(dist, 1e-12))[:, None]
    mass = model.mass[:, 0] + np.where(held, model.mass[:, OBJECT_INDEX], 0.0)
    force = mass[:, None] * (v_des - palm_vel) / dt - np.where(held[:, None], obj_external, 0.0)
    size = np.sqrt((force * force).sum(axis=-1))
    scale = np.minimum(1.0, model.lift_force / np.maximum(size, 1e-12))
    return force * scale[:, None]


def transfer(
    model,
    f_palm: np.ndarray,
    f_obj: np.ndarray,
    v_palm: np.ndarray,
    v_obj: np.ndarray,
    coupled: np.ndarray,
    inst: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Algorithm 3: total forces on palm and object and the transferred force, each ``(B, 3)`` N.

    ``f_palm``, ``f_obj``: external forces; ``coupled``: ``(B,)`` the object is held (one body);
    ``inst``: ``(B,)`` first coupled step (equalise velocities). Where not coupled the forces pass
    through unchanged and the transferred force is 0.
    """
    m_h = model.mass[:, 0, None]
    m_o = model.mass[:, OBJECT_INDEX, None]
    total = m_h + m_o
    mass_adjust = np.where(coupled[:, None], (m_o * f_palm - m_h * f_obj) / total, 0.0)
    first = (coupled & inst)[:, None]
    dt = model.dt[:, None]
    v_common = (m_h * v_palm + m_o * v_obj) / total
    inst_palm = np.where(first, m_h * (v_common - v_palm) / dt, 0.0)
    inst_obj = np.where(first, m_o * (v_common - v_obj) / dt, 0.0)
    return f_palm - mass_adjust + inst_palm, f_obj + mass_adjust + inst_obj, mass_adjust
