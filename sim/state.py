"""The dynamic side of a simulation: a frozen dataclass of arrays with a leading batch axis B.

Every particle array follows ``names.PARTICLES`` (15 hand particles, then the object at index 15);
``q`` follows ``names.JOINTS``. Flags that depend on the positions (``gap``, ``collided``, ``done``,
``held``) are those *of this state's positions*: the step computes them after moving, so the next step
(and a logger or the metrics) reads them without recomputing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import contact, fingers
from .kinematics import FINGER_Q0, forward_kinematics, local_positions
from .model import Model
from .names import OBJECT_INDEX, PHASES

APPROACH, CLOSE, LIFT, CARRY, RELEASE = (
    PHASES.index(p) for p in ("approach", "close", "lift", "carry", "release")
)


@dataclass(frozen=True, eq=False)
class State:
    """One instant of B scenarios."""

    t: np.ndarray  # (B,) s, simulated time
    phase: np.ndarray  # (B,) int8, index into names.PHASES
    pos: np.ndarray  # (B, 16, 3) m, particle centres (world)
    vel: np.ndarray  # (B, 16, 3) m/s; fingers: position change over the last step / dt
    force: (
        np.ndarray
    )  # (B, 16, 3) N, total force applied in the last step (fingers: the palm's, as in the paper)
    stored_force: np.ndarray  # (B, 16, 3) N, the force transferred hand <-> object in the last step:
    #                           object: what the hand gave it (massAdjust N, or the contact cancellation);
    #                           palm and fingers: the opposite
    collided: np.ndarray  # (B, 16) bool, contact flags: hand particle within its epsilon of the object;
    #                       object: any hand particle in contact
    gap: np.ndarray  # (B, 15) m, surface gap |c_i − c_o| − r_i − r_o of each hand particle (< 0: penetration)
    q: np.ndarray  # (B, 25) the degrees of freedom, names.JOINTS order: palm_t* (m) = pos[:, 0],
    #                palm_r* (rad) = Euler angles of rot (R = Ry·Rx·Rz), finger joints (rad)
    rot: np.ndarray  # (B, 3, 3) palm rotation (palm frame -> world; columns = palm x, y, forward z)
    local: np.ndarray  # (B, 15, 3) m, hand particles in the palm frame (the chain's end effectors, cached)
    done: np.ndarray  # (B, 14) bool, flexion joint finished closing (kinematics.FLEXION_JOINTS order):
    #                   a phalanx in its subtree touches the object, or it is at its limit
    held: np.ndarray  # (B,) bool, force-closure proxy: (palm or thumb) and an opposing finger in contact
    inst: np.ndarray  # (B,) bool, the paper's inst: the next coupled step is the first (velocities equalised)
    ground_on: np.ndarray  # (B,) bool, the ground spring acts ('paper' ground: off after first hand contact)
    lift_start: np.ndarray  # (B,) m, palm height when the lift began (nan before)
    arm_target: np.ndarray  # (B, 3) m, where the arm holds or carries the palm in carry/release (nan before)

    @property
    def palm_pos(self) -> np.ndarray:
        """(B, 3) m."""
        return self.pos[:, 0]

    @property
    def object_pos(self) -> np.ndarray:
        """(B, 3) m."""
        return self.pos[:, OBJECT_INDEX]

    @property
    def finger_q(self) -> np.ndarray:
        """(B, 19) rad, finger joints in names.FINGER_JOINTS order."""
        return self.q[:, FINGER_Q0:]


def initial_state(model: Model) -> State:
    """The state at t = 0: palm at its start pose, fingers at rest, everything at rest."""
    b = model.batch
    finger_q = model.joint_rest.copy()
    local = local_positions(model, finger_q)
    hand = forward_kinematics(model, model.start_pos, model.start_rot, finger_q)
    pos = np.concatenate([hand, model.object_start[:, None, :]], axis=1)
    gap = contact.gaps(model, pos)
    collided = contact.contact_flags(model, gap)
    q = np.concatenate([model.start_pos, model.start_euler, finger_q], axis=1)
    zeros = np.zeros((b, OBJECT_INDEX + 1, 3))
    return State(
        t=np.zeros(b),
        phase=np.full(b, APPROACH, dtype=np.int8),
        pos=pos,
        vel=zeros,
        force=zeros.copy(),
        stored_force=zeros.copy(),
        collided=collided,
        gap=gap,
        q=q,
        rot=model.start_rot.copy(),
        local=local,
        done=fingers.joints_done(model, collided, finger_q),
        held=contact.held(collided),
        inst=np.ones(b, dtype=bool),
        ground_on=np.ones(b, dtype=bool),
        lift_start=np.full(b, np.nan),
        arm_target=np.full((b, 3), np.nan),
    )
