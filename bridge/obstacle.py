"""The dry-run's obstacle: the simulated object blocks the mock servos as a real one would.

``SimObstacle`` is the ``obstacle`` hook of ``bridge.buses.mock.MockBus``: given the ticks the servos
are about to reach, it maps them back to finger joint angles (``JointMap.to_joints``, the rest of the
pose from the live simulation), places the hand's spheres with the simulation's forward kinematics, and
blocks every servo whose phalanges would sink into the object deeper than ``tolerance`` at the first
tick where they do (within one motion step of the surface). A blocked servo then reports a load,
which is how a dry-run exercises closing on contact by load; it is free again once it backs away.

The hand is placed at the *simulated* palm, whatever the palm's own servos (an arm) read: the object
is where the simulation has it relative to its palm, and a grasped object moves with the hand that
carries it, so an arm lagging the simulation does not pull the fingers off it. (The palm's servos are
therefore never blocked here; the simulation's palm stops at the object itself.)

``margin`` grows the object (m), e.g. to test that load-based contact stops a finger before the
simulation's own contact would.
"""

from __future__ import annotations

import numpy as np

from sim.kinematics import FINGER_Q0, forward_kinematics_q
from sim.names import HAND_PARTICLES, OBJECT_INDEX, PHALANGES, finger_phalanges

from .jointmap import JointMap


def carried_particles(joint: str) -> list[int]:
    """Indices (into HAND_PARTICLES) of the spheres a joint moves: its phalanx and those beyond it."""
    finger, _, rest = joint.partition("_")
    phalanx = rest.rpartition("_")[0]
    if finger == "palm" or phalanx not in PHALANGES:
        return list(range(len(HAND_PARTICLES)))
    chain = finger_phalanges(finger)
    return [HAND_PARTICLES.index(f"{finger}_{p}") for p in chain[chain.index(phalanx) :]]


class SimObstacle:
    """Blocks finger servos at the simulated object. ``source`` is a ``SimulationSource``."""

    def __init__(self, jointmap: JointMap, source, *, margin: float = 0.0, tolerance: float = 1e-4):
        self.jointmap = jointmap
        self.source = source
        self.margin = float(margin)
        self.tolerance = float(tolerance)
        self._carried = []
        for s in jointmap.servos:
            idx = sorted({i for j in s.joints for i in carried_particles(j)})
            self._carried.append(np.array(idx, dtype=int))
        self._block: dict[int, int] = {}

    def __call__(self, proposed: dict[int, int]) -> dict[int, int | None]:
        state, model = self.source.state, self.source.model
        q = self.jointmap.to_joints(proposed, default=state.q[0])
        q[:FINGER_Q0] = state.q[0, :FINGER_Q0]  # the simulated palm (see above)
        spheres = forward_kinematics_q(model, q[None, :])[0]  # (15, 3)
        centre = state.pos[0, OBJECT_INDEX]
        gap = (
            np.linalg.norm(spheres - centre, axis=1)
            - model.radius[0, : len(HAND_PARTICLES)]
            - (model.radius[0, OBJECT_INDEX] + self.margin)
        )
        blocks: dict[int, int | None] = {}
        for sid, idx in zip(self.jointmap.ids, self._carried, strict=True):
            if sid not in proposed:
                continue
            if idx.size and np.min(gap[idx]) < -self.tolerance:
                blocks[sid] = self._block.setdefault(sid, proposed[sid])
            else:
                self._block.pop(sid, None)
                blocks[sid] = None
        return blocks
