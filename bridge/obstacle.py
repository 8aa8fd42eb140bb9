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

It is called on every motion step of every mock bus, so it works on arrays: ``block_ticks(ids,
ticks)`` (the mock bus's array form) maps the ticks back with ``JointMap.to_joints_array`` (one
matrix product), places the spheres with the simulation's own compiled forward kinematics into
buffers allocated once, and finds every blocked servo with one masked test of the (servo, sphere)
table of which spheres each servo moves. ``__call__`` is the same on dicts.
"""

from __future__ import annotations

import numpy as np

from sim import kinematics
from sim.names import FINGER_JOINTS, HAND_PARTICLES, OBJECT_INDEX, PHALANGES, finger_phalanges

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
        n = len(jointmap.ids)
        # moves[i, k]: servo i (jointmap order) moves hand sphere k
        self._moves = np.zeros((n, len(HAND_PARTICLES)), dtype=bool)
        for i, s in enumerate(jointmap.servos):
            for j in s.joints:
                self._moves[i, carried_particles(j)] = True
        self._held = np.full(n, np.nan)  # the tick each servo is blocked at, NaN = free
        # a bus's IDs -> (their jointmap rows, those rows of ``_moves``, whether they are all, in order)
        self._where: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray, bool]] = {}
        self._par = self._radius = None  # the source model's parameters, and its radii (a view of them)
        # the compiled forward kinematics' arguments and outputs, for a batch of one
        self._palm, self._angles = np.empty((1, 3)), np.empty((1, 3))
        self._rot, self._fq = np.empty((1, 3, 3)), np.empty((1, len(FINGER_JOINTS)))
        self._out, self._local = np.empty((1, len(HAND_PARTICLES), 3)), np.empty((1, len(HAND_PARTICLES), 3))
        self._chain = np.empty((kinematics.CHAIN_ROWS, 3))

    def _spheres(self, q: np.ndarray) -> np.ndarray:
        """The 15 hand spheres (15, 3) at joints q (25,): ``sim.kinematics.forward_kinematics_q``
        without its per-call copies (the batch entry points it calls, on buffers kept here)."""
        self._palm[0] = q[0:3]
        self._angles[0] = q[3:6]
        self._fq[0] = q[kinematics.FINGER_Q0 :]
        kinematics._euler_batch(self._angles, self._rot)
        model = self.source.model
        kinematics._fk_batch(model.par, self._palm, self._rot, self._fq, self._out, self._local, self._chain)
        return self._out[0]

    def block_ticks(self, ids: tuple[int, ...], ticks: np.ndarray) -> np.ndarray:
        """The block tick of each servo of ``ids`` (NaN: free) for the ticks (same order) it is about
        to reach; servos of the hand not in ``ids`` count as unknown (NaN), as ``to_joints`` has it."""
        where = self._where.get(ids)
        if where is None:
            rows = np.array([self.jointmap.index[sid] for sid in ids], dtype=np.intp)
            every = np.array_equal(rows, np.arange(len(self.jointmap.ids)))  # the whole hand, in order
            where = self._where[ids] = (rows, self._moves[rows], every)
        rows, moves, every = where
        state, model = self.source.state, self.source.model
        if model.par is not self._par:  # the radii as the model holds them (a view: never a stale copy)
            self._par, self._radius = model.par, model.radius
        if every:
            full = np.asarray(ticks, dtype=float)
        else:
            full = np.full(len(self.jointmap.ids), np.nan)
            full[rows] = ticks
        q = self.jointmap.to_joints_array(full, default=state.q[0])
        q[: kinematics.FINGER_Q0] = state.q[0, : kinematics.FINGER_Q0]  # the simulated palm (see above)
        spheres = self._spheres(q)
        centre = state.pos[0, OBJECT_INDEX]
        radius = self._radius
        gap = (
            np.sqrt(((spheres - centre) ** 2).sum(axis=1))
            - radius[0, : len(HAND_PARTICLES)]
            - (radius[0, OBJECT_INDEX] + self.margin)
        )
        inside = gap < -self.tolerance  # NaN (an unknown joint) is never inside
        if not inside.any():  # nothing in the object: every servo free
            self._held[rows] = np.nan
            return np.full(len(rows), np.nan)
        blocked = (moves & inside).any(axis=1)
        held = self._held[rows]
        held = np.where(blocked, np.where(np.isnan(held), ticks, held), np.nan)  # kept while blocked
        self._held[rows] = held
        return held

    def __call__(self, proposed: dict[int, int]) -> dict[int, int | None]:
        ids = tuple(proposed)
        got = self.block_ticks(ids, np.array([float(proposed[sid]) for sid in ids]))
        return {sid: None if np.isnan(b) else int(b) for sid, b in zip(ids, got, strict=True)}
