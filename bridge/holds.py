"""Closing on contact by load: which finger joints the physical hand holds, and what it senses.

The physical form of the paper's "rotate until collided": when a servo's measured load passes its
``load_threshold`` while the hand grasps, the flexion joints it drives are *held*:

- in the simulation, at the angles measured from the servos (``JointMap.to_joints`` of the fresh
  positions), with the phalanges those joints carry counted as in contact (:meth:`ContactHolds.sensed`,
  handed to the source, ``sim.sensed``): the simulation then makes the grasp the hand makes;
- on the bus, at a goal ``SQUEEZE_RAD`` beyond the measured angle (or the goal commanded when the load
  passed, if that is further; :meth:`ContactHolds.apply`, and the joint map's limits still clamp it):
  the servo keeps pressing, so the grip does not slacken when the simulation's joint stops at the
  measured angle, and a small shift of the object in the hand does not free the finger. The servo's
  own torque (or current) limit bounds how hard it presses.

A hold ends when the servo's load falls below ``RELEASE_FRACTION`` of its threshold (the object moved
away or fell: the finger may close again), or when the source opens the joint below the held angle
(the release phase).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.names import JOINT_INDEX

from .buses.present import PresentRead
from .handfile import Hand
from .jointmap import JointMap
from .obstacle import carried_particles

FLEXION_SUFFIXES = ("_proximal_x", "_intermediate_x", "_distal_x")
RELEASE_FRACTION = 0.5  # a held servo whose load falls below this part of its threshold lets go
SQUEEZE_RAD = 0.05  # a held servo presses to this far beyond where its joint was measured (about 3°)
OPEN_TOL_RAD = 1e-3  # the source opens a held joint when it commands it this far below the held angle


@dataclass(frozen=True)
class Hold:
    servo_id: int
    goal: float  # rad: the angle the servo keeps pressing to
    at: float  # rad: the angle measured from the servos then, where the simulation holds the joint


class ContactHolds:
    """The hand's holds during one run."""

    def __init__(self, hand: Hand, jointmap: JointMap):
        self.hand = hand
        self.jointmap = jointmap
        self.holds: dict[str, Hold] = {}
        self.ever: dict[str, Hold] = {}  # every joint held during the run -> its last hold
        # per servo, in the joint map's order: its load threshold (NaN: none), its flexion joints
        self._servos = tuple(hand.servo(sid) for sid in jointmap.ids)
        self._threshold = np.array([s.load_threshold for s in self._servos], dtype=float)  # None: NaN
        self._release = RELEASE_FRACTION * self._threshold
        self._carried: dict[str, tuple[int, ...]] = {}  # joint -> ``carried_particles`` (names only)
        self._flexions = tuple([j for j in s.joints if j.endswith(FLEXION_SUFFIXES)] for s in self._servos)

    def update_arrays(self, read: PresentRead, q: np.ndarray) -> list[str]:
        """Start the holds of servos whose fresh load (``read.load_ok``) passed their threshold, end
        those whose load fell away; ``read`` in the joint map's order, ``q``: the angles commanded
        this cycle. Returns the events, one line each, in the servos' order."""
        loads = read.loads
        magnitude = np.abs(loads)  # against a NaN threshold (none): never over, never under
        over = read.load_ok & (magnitude >= self._threshold)
        under = read.load_ok & (magnitude < self._release)
        if self.holds:
            holding = {h.servo_id for h in self.holds.values()}
            under &= np.array([sid in holding for sid in read.ids], dtype=bool)
        else:
            under[:] = False
        if not (over.any() or under.any()):
            return []
        events: list[str] = []
        measured = None
        for i in np.flatnonzero(over | under):
            s, value = self._servos[i], loads[i]  # formats as read (a NumPy int prints as an int)
            flexions = self._flexions[i]
            if over[i]:
                new = [j for j in flexions if j not in self.holds]
                if not new:
                    continue
                if measured is None:
                    measured = self.measured_array(read, q)
                for j in new:
                    k = JOINT_INDEX[j]
                    at = min(float(measured[k]) if np.isfinite(measured[k]) else float(q[k]), float(q[k]))
                    self.holds[j] = Hold(s.id, max(float(q[k]), at + SQUEEZE_RAD), at)
                    self.ever[j] = self.holds[j]
                    events.append(
                        f"contact: {s.describe()} load {value} >= {s.load_threshold:g}, "
                        f"{j} holds at {self.holds[j].at:.4f} rad"
                    )
            else:
                gone = [j for j in flexions if j in self.holds and self.holds[j].servo_id == s.id]
                for j in gone:
                    del self.holds[j]
                if gone:
                    events.append(
                        f"contact released: {s.describe()} load {value} < "
                        f"{RELEASE_FRACTION * s.load_threshold:g}, {', '.join(gone)} free"
                    )
        return events

    def measured_array(self, read: PresentRead, q: np.ndarray) -> np.ndarray:
        """The joint angles (25,) the fresh positions of ``read`` give (in the joint map's order,
        ``read.ok``: fresh); NaN where a servo's read failed."""
        ticks = np.where(read.ok, read.positions, np.nan)
        return self.jointmap.to_joints_array(ticks, default=q)

    def apply(self, q: np.ndarray) -> np.ndarray:
        """The angles to command: a held joint goes to its hold's goal, unless the source opens it
        below the held angle, which ends the hold."""
        if not self.holds:
            return q
        q = q.copy()
        for j in list(self.holds):
            h, i = self.holds[j], JOINT_INDEX[j]
            if not np.isfinite(q[i]):
                continue
            if q[i] < h.at - OPEN_TOL_RAD:
                del self.holds[j]
            else:
                q[i] = h.goal
        return q

    def sensed(self) -> tuple[dict[str, float], list[int]]:
        """For the simulation: {held joint: measured angle}, and the hand particles in contact (the
        phalanges each held joint carries)."""
        carried = self._carried
        for j in self.holds:
            if j not in carried:
                carried[j] = tuple(carried_particles(j))
        touched = sorted({i for j in self.holds for i in carried[j]})
        return {j: h.at for j, h in self.holds.items()}, touched

    def report(self) -> dict[str, dict[str, float]]:
        """The contacts the hand sensed during the run: {servo: {joint: held angle (rad)}}."""
        out: dict[str, dict[str, float]] = {}
        for j, h in self.ever.items():
            out.setdefault(self.hand.servo(h.servo_id).describe(), {})[j] = round(h.at, 6)
        return out
