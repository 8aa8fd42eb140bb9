"""The dynamic side of a simulation: a frozen dataclass of arrays with a leading batch axis B.

Every particle array follows ``names.PARTICLES`` (15 hand particles, then the object at index 15);
``q`` follows ``names.JOINTS``. ``gap`` and ``collided`` are those *of this state's positions*: the
step computes them after moving, so the next step (and a logger or the metrics) reads them without
recomputing. Derived flags have functions: ``fingers.joints_done(model, state.collided, state.finger_q)``
and ``contact.held(state.collided)`` (also ``State.held``).

Memory layout: ``pos``, ``vel``, ``force``, ``stored_force`` and ``local`` are ``(B, N, 3)`` views of
component-first ``(3, B, N)`` buffers and ``rot`` a ``(B, 3, 3)`` view of a ``(3, 3, B)`` buffer (the
step works on x, y, z rows; see :func:`components`). They index like any array; ``np.ascontiguousarray``
gives a packed copy. A State built from ordinary arrays works too (the step is then a little slower).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import contact
from .kinematics import FINGER_Q0, local_components, world_components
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
    inst: np.ndarray  # (B,) bool, the paper's inst: the next coupled step is the first (velocities equalised)
    ground_on: np.ndarray  # (B,) bool, the ground spring acts ('paper' ground: off after first hand contact)
    lift_start: np.ndarray  # (B,) m, palm height when the lift began (nan before)
    arm_target: np.ndarray  # (B, 3) m, where the arm holds or carries the palm in carry/release (nan before)

    @property
    def held(self) -> np.ndarray:
        """(B,) bool, the force-closure proxy of ``contact.held``."""
        return contact.held(self.collided)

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


def assemble(**values: np.ndarray) -> State:
    """A State from all its fields, without the frozen dataclass's ``__init__`` (which sets each of the
    15 fields through ``object.__setattr__``; the step builds one State per step). Same object as
    ``State(**values)``."""
    out = object.__new__(State)
    out.__dict__.update(values)
    return out


def components(x: np.ndarray) -> np.ndarray:
    """``(B, N, 3)`` -> its ``(3, B, N)`` view (a contiguous array for the State's own buffers)."""
    return x.transpose(2, 0, 1)


def from_components(buf: np.ndarray) -> np.ndarray:
    """``(3, B, N)`` buffer -> the ``(B, N, 3)`` view a State stores."""
    return buf.transpose(1, 2, 0)


def rot_components(rot: np.ndarray) -> np.ndarray:
    """``(B, 3, 3)`` -> ``(3, 3, B)`` view: ``[i, j]`` is R_ij for every scenario."""
    return rot.transpose(1, 2, 0)


def initial_state(model: Model) -> State:
    """The state at t = 0: palm at its start pose, fingers at rest, everything at rest."""
    b = model.batch
    finger_q = model.joint_rest.copy()
    local = np.zeros((3, b, OBJECT_INDEX))
    local[...] = local_components(model, finger_q)
    rot = np.empty((3, 3, b))
    rot[...] = rot_components(model.start_rot)
    pos = np.empty((3, b, OBJECT_INDEX + 1))
    pos[:, :, :OBJECT_INDEX] = world_components(model.start_pos.T, rot, local)
    pos[:, :, OBJECT_INDEX] = model.object_start.T
    gap = contact.gaps_components(model, pos)
    q = np.concatenate([model.start_pos, model.start_euler, finger_q], axis=1)
    return State(
        t=np.zeros(b),
        phase=np.full(b, APPROACH, dtype=np.int8),
        pos=from_components(pos),
        vel=from_components(np.zeros((3, b, OBJECT_INDEX + 1))),
        force=from_components(np.zeros((3, b, OBJECT_INDEX + 1))),
        stored_force=from_components(np.zeros((3, b, OBJECT_INDEX + 1))),
        collided=contact.contact_flags(model, gap),
        gap=gap,
        q=q,
        rot=rot.transpose(2, 0, 1),
        local=from_components(local),
        inst=np.ones(b, dtype=bool),
        ground_on=np.ones(b, dtype=bool),
        lift_start=np.full(b, np.nan),
        arm_target=np.full((b, 3), np.nan),
    )
