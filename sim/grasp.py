"""Which grasp an object gets, power or pinch, and where a pinch holds it (the paper's §5.1 future
work: "adjust ... the rotation of the entire hand, to better position itself to grasp the object no
matter what size").

**Power** (the paper's grasp): the palm is pushed to the object's surface, aimed at its centre, and
every finger closes around it.

**Pinch**, for an object too small for that: the thumb tip closes against the index and middle
fingertips, so the palm stops short and the object must be where those tips meet. From the hand
geometry, once per hand:

- the *closing path*: every flexion turning at the same rate from its rest angle (as ``sim.fingers``
  closes them), the abductions held, sampled every ``PATH_STEP`` rad up to the largest flexion range;
  a finger's first contact with an object on this path is its first contact in the simulation, since
  until then nothing stops it;
- the *pinch point* ``P0`` (palm frame): where the thumb tip comes nearest the point between the index
  and middle tips, the middle of the two; for an object of radius r the object's centre is held at
  ``P0`` moved out along the palm normal until the palm's surface clears the object by
  ``PALM_CLEARANCE`` (a bigger ball cannot sit as deep);
- the *switch radius*: the smallest object a power grasp closes on, found by bisection: with the
  object against the palm where the aim puts it, ``(0, 0, r_palm + r)``, the thumb and at least one
  opposing finger touch it on the closing path. ``hand.grasp: auto`` pinches below it.

In the step, a pinch changes only the approach (:func:`approach_points`): the palm is aimed so the
object lies on the line through ``P`` along the palm normal (the aim point is the object less the
pinch point's sideways offset, turned with the palm), pushed until the object's centre is at ``P``
(the goal is the object less ``R·P``), and the fingers close once it is there (:func:`at_pinch`, within
``PINCH_TOL``) or any hand sphere touches it. The contact, the force transfer and the held test
(``contact.held``: the thumb and one opposing phalanx) are the power grasp's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import aim
from .infra.jit import jit
from .kinematics import FLEXION_INDEX, SLOT_PARTICLE, local_positions_of
from .names import OBJECT_INDEX

GRASPS: tuple[str, ...] = ("auto", "power", "pinch")
PATH_STEP = 0.005  # rad between samples of the closing path
PALM_CLEARANCE = 0.002  # m: the palm's surface stays this far from a pinched object (> epsilon.palm)
PINCH_TOL = 0.001  # m: the object is at the pinch point within this
SWITCH_TOL = 1e-4  # m: the switch radius's bisection stops at this width
_THUMB, _INDEX, _MIDDLE = 0, 1, 2


@dataclass(frozen=True)
class GraspChoice:
    """One scenario's grasp: ``kind`` "power" or "pinch", how it was chosen (``mode``: the scenario's
    ``hand.grasp``), the hand's ``switch_radius`` (m; inf: a power grasp closes on no object) and the
    ``pinch_point`` (palm frame, m) where a pinch holds this object's centre."""

    kind: str
    mode: str
    switch_radius: float
    pinch_point: tuple[float, float, float]

    def as_dict(self) -> dict:
        return {
            "grasp": self.kind,
            "grasp_mode": self.mode,
            "pinch_below_m": self.switch_radius if math.isfinite(self.switch_radius) else None,
            "pinch_point_m": list(self.pinch_point),
        }


def closing_path(par_row) -> np.ndarray:
    """``(N, 15, 3)``: the hand particles in the palm frame along the free closing path of one
    scenario's hand (``par_row``: its ``Model.par`` record)."""
    rest, top = par_row["joint_rest"], par_row["joint_max"]
    flex = np.zeros(rest.shape[0], dtype=bool)
    flex[FLEXION_INDEX[FLEXION_INDEX >= 0]] = True
    span = float(np.max((top - rest)[flex]))
    turn = np.arange(0.0, span + PATH_STEP, PATH_STEP)[:, None]
    q = np.where(flex, np.minimum(rest + turn, top), rest)
    return local_positions_of(np.repeat(np.asarray(par_row)[None], q.shape[0]), q)


def _fingers_touching(path: np.ndarray, sphere_radius: np.ndarray, centre, radius: float) -> np.ndarray:
    """``(5,)`` bool: each finger has a sphere that touches an object (``centre``, ``radius``; palm
    frame) somewhere on the closing path."""
    gap = np.linalg.norm(path - np.asarray(centre), axis=2) - (sphere_radius + radius)
    reached = gap.min(axis=0) <= 0.0
    return np.array([any(reached[i] for i in SLOT_PARTICLE[f] if i >= 0) for f in range(5)])


def power_closes(path: np.ndarray, sphere_radius: np.ndarray, radius: float) -> bool:
    """A power grasp closes on an object of ``radius``: against the palm where the aim puts it, the
    thumb and at least one opposing finger touch it on the closing path."""
    touch = _fingers_touching(path, sphere_radius, (0.0, 0.0, sphere_radius[0] + radius), radius)
    return bool(touch[_THUMB] and touch[1:].any())


def switch_radius(path: np.ndarray, sphere_radius: np.ndarray, largest: float = 0.5) -> float:
    """The smallest object radius (m) a power grasp closes on (:func:`power_closes`, by bisection
    to ``SWITCH_TOL``); inf if not even ``largest`` closes."""
    if not power_closes(path, sphere_radius, largest):
        return math.inf
    low, high = 0.0, largest
    while high - low > SWITCH_TOL:
        mid = 0.5 * (low + high)
        low, high = (low, mid) if power_closes(path, sphere_radius, mid) else (mid, high)
    return high


def pinch_point(path: np.ndarray, sphere_radius: np.ndarray, radius: float) -> np.ndarray:
    """``(3,)`` palm frame: where a pinch holds the centre of an object of ``radius``."""
    thumb = path[:, SLOT_PARTICLE[_THUMB, 1]]
    fingertips = 0.5 * (path[:, SLOT_PARTICLE[_INDEX, 2]] + path[:, SLOT_PARTICLE[_MIDDLE, 2]])
    k = int(np.argmin(np.linalg.norm(thumb - fingertips, axis=1)))
    point = 0.5 * (thumb[k] + fingertips[k])
    clear = sphere_radius[0] + radius + PALM_CLEARANCE  # the palm's centre to the object's centre
    side = point[0] ** 2 + point[1] ** 2
    point[2] = max(point[2], math.sqrt(max(clear * clear - side, 0.0)))
    return point


def choose(
    mode: str, radius: float, path: np.ndarray, sphere_radius: np.ndarray, switch: float
) -> GraspChoice:
    """The grasp for an object of ``radius`` with ``hand.grasp`` = ``mode`` (``GRASPS``), the hand's
    closing ``path`` and :func:`switch_radius` ``switch``."""
    if mode not in GRASPS:
        raise ValueError(f"hand.grasp must be one of {', '.join(GRASPS)}, got {mode!r}")
    kind = mode if mode != "auto" else ("pinch" if radius < switch else "power")
    point = pinch_point(path, sphere_radius, radius)
    return GraspChoice(kind, mode, switch, (float(point[0]), float(point[1]), float(point[2])))


@jit
def _side(p, r, i):
    """Component ``i`` of the pinch point's sideways offset turned with the palm, R·(Px, Py, 0)."""
    return r[i, 0] * p.pinch_point[0] + r[i, 1] * p.pinch_point[1]


@jit
def approach_points(p, r, obj, aim, goal):
    """Where the approach aims the palm's forward axis (``aim``) and where it takes the palm's centre
    (``goal``), for the object at ``obj``, the palm turned by ``r``. Power: both are the object (the
    palm stops at its surface). Pinch: ``aim`` = obj − R·(Px, Py, 0), ``goal`` = obj − R·P."""
    for i in range(3):
        aim[i] = obj[i]
        goal[i] = obj[i]
        if p.pinch:
            aim[i] -= _side(p, r, i)
            goal[i] -= _side(p, r, i) + r[i, 2] * p.pinch_point[2]


@jit
def at_pinch(p, r, pos):
    """A pinch's palm has arrived: the object's centre (``pos``: the scenario's (16, 3) positions, the
    palm turned by ``r``) is within PINCH_TOL of the pinch point."""
    e = 0.0
    for j in range(3):
        local = (
            (pos[OBJECT_INDEX, 0] - pos[0, 0]) * r[0, j]
            + (pos[OBJECT_INDEX, 1] - pos[0, 1]) * r[1, j]
            + (pos[OBJECT_INDEX, 2] - pos[0, 2]) * r[2, j]
        )
        e += (local - p.pinch_point[j]) ** 2
    return e <= PINCH_TOL * PINCH_TOL


@jit
def aim_error(p, r, palm, obj):
    """rad: the angle between the palm's forward axis and the direction to the grasp's aim point
    (the object for a power grasp, :func:`approach_points`'s ``aim`` for a pinch)."""
    if not p.pinch:
        return aim.aim_error(r, palm, obj)
    return aim.aim_error(r, palm, (obj[0] - _side(p, r, 0), obj[1] - _side(p, r, 1), obj[2] - _side(p, r, 2)))
