"""Closing on contact by load: which finger joints the physical hand holds, and what it senses.

The physical form of the paper's "rotate until collided": when a servo's measured load passes its
``load_threshold`` while the hand grasps, the flexion joints it drives are *held*:

- in the simulation, at the angles measured from the servos (``JointMap.to_joints`` of the fresh
  positions), with the phalanges those joints carry counted as in contact (:meth:`ContactHolds.sensed`,
  handed to the source, ``sim.sensed``): the simulation then makes the grasp the hand makes;
- on the bus, at the goal commanded when the load passed (:meth:`ContactHolds.apply`): the servo
  keeps pressing where it pressed, so the grip does not slacken when the simulation's joint stops at
  the measured angle.

A hold ends when the servo's load falls below ``RELEASE_FRACTION`` of its threshold (the object moved
away or fell: the finger may close again), or when the source opens the joint below the held angle
(the release phase).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from sim.names import JOINT_INDEX

from .buses.base import Reading
from .handfile import Hand
from .jointmap import JointMap
from .obstacle import carried_particles

FLEXION_SUFFIXES = ("_proximal_x", "_intermediate_x", "_distal_x")
RELEASE_FRACTION = 0.5  # a held servo whose load falls below this part of its threshold lets go
OPEN_TOL_RAD = 1e-3  # the source opens a held joint when it commands it this far below the held angle


@dataclass(frozen=True)
class Hold:
    servo_id: int
    goal: float  # rad: the angle commanded when the load passed, which the servo keeps pressing to
    at: float  # rad: the angle measured from the servos then, where the simulation holds the joint


class ContactHolds:
    """The hand's holds during one run."""

    def __init__(self, hand: Hand, jointmap: JointMap):
        self.hand = hand
        self.jointmap = jointmap
        self.holds: dict[str, Hold] = {}
        self.ever: dict[str, Hold] = {}  # every joint held during the run -> its last hold

    def update(self, positions: Mapping[int, Reading], loads: Mapping[int, Reading], q: np.ndarray) -> list[str]:
        """Start the holds of servos whose fresh load passed their threshold, end those whose load
        fell away; ``q``: the angles commanded this cycle. Returns the events, one line each."""
        events: list[str] = []
        measured = None
        for s in self.hand.servos:
            r = loads.get(s.id)
            if s.load_threshold is None or r is None or not r.ok or r.value is None:
                continue  # no fresh load: nothing is decided on an old one
            flexions = [j for j in s.joints if j.endswith(FLEXION_SUFFIXES)]
            if abs(r.value) >= s.load_threshold:
                new = [j for j in flexions if j not in self.holds]
                if not new:
                    continue
                if measured is None:
                    measured = self.measured(positions, q)
                for j in new:
                    i = JOINT_INDEX[j]
                    at = float(measured[i]) if np.isfinite(measured[i]) else float(q[i])
                    self.holds[j] = Hold(s.id, float(q[i]), min(at, float(q[i])))
                    self.ever[j] = self.holds[j]
                    events.append(
                        f"contact: {s.describe()} load {r.value} >= {s.load_threshold:g}, "
                        f"{j} holds at {self.holds[j].at:.4f} rad"
                    )
            elif abs(r.value) < RELEASE_FRACTION * s.load_threshold:
                gone = [j for j in flexions if j in self.holds and self.holds[j].servo_id == s.id]
                for j in gone:
                    del self.holds[j]
                if gone:
                    events.append(
                        f"contact released: {s.describe()} load {r.value} < "
                        f"{RELEASE_FRACTION * s.load_threshold:g}, {', '.join(gone)} free"
                    )
        return events

    def measured(self, positions: Mapping[int, Reading], q: np.ndarray) -> np.ndarray:
        """The joint angles (25,) the fresh positions give; NaN where a servo's read failed."""
        ticks = {sid: r.value for sid, r in positions.items() if r.ok and r.value is not None}
        return self.jointmap.to_joints(ticks, default=q)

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
        touched = sorted({i for j in self.holds for i in carried_particles(j)})
        return {j: h.at for j, h in self.holds.items()}, touched

    def report(self) -> dict[str, dict[str, float]]:
        """The contacts the hand sensed during the run: {servo: {joint: held angle (rad)}}."""
        out: dict[str, dict[str, float]] = {}
        for j, h in self.ever.items():
            out.setdefault(self.hand.servo(h.servo_id).describe(), {})[j] = round(h.at, 6)
        return out
