"""The integrator: the paper's explicit forward Euler, pass 2 of Algorithm 1.

For each dynamic particle (the palm and the object) the new position comes from the *old* velocity
and the new velocity from this step's total force:

    x' = x + v · dt,    v' = v + F · dt / m

(the paper's two passes: all forces first, from the current state, then every particle moves). The
phalanges are kinematic: the chain places them from the palm (``sim.kinematics``).
"""

from __future__ import annotations

from .infra.jit import jit


@jit
def euler_pass(x, v, f, m, dt, x_new, v_new):
    """One explicit Euler step of a particle of mass ``m``: position ``x`` and velocity ``v`` (3,)
    under force ``f`` (3,) into ``x_new`` and ``v_new``."""
    dt_m = dt / m
    for i in range(3):
        x_new[i] = x[i] + v[i] * dt
        v_new[i] = v[i] + f[i] * dt_m
