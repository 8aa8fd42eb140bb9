"""The static side of a simulation: a batch of B scenarios as one record per scenario (brax's ``System``).

``build_model(scenarios)`` reads each scenario's hand geometry and parameters once; the step never
looks at a ``Scenario`` again. Every parameter the physics reads is declared once, in ``PARAMS``
(name, shape, unit, meaning, and how it comes from the scenario and its hand geometry); the batch is
a numpy record array ``Model.par`` of shape ``(B,)`` with one field per parameter. The compiled step
reads one scenario's record (``p = model.par[b]``, ``p.dt``, ``p.knuckle[f]``); Python reads a
field over the batch as an attribute of the model (``model.dt`` is ``model.par["dt"]``, shape ``(B,)``;
``model.radius`` is ``(B, 16)``). Adding a parameter is one line in ``PARAMS`` plus its use.

Per-particle fields follow ``names.PARTICLES`` (15 hand particles, then the object at index 15);
per-(finger, phalanx) slot fields are ``(5, 3)`` in ``names.FINGERS`` × ``names.PHALANGES`` order (the
thumb's missing distal slot holds zeros); finger-joint fields follow ``names.FINGER_JOINTS`` (19).

World frame: y up, the ground is the plane y = 0, SI units (m, kg, s, N, rad). Gravity is 9.8 m/s²
along −y when ``scenario.gravity`` is true, else 0. The hand is weightless (the arm holds it): gravity
acts on the object only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import grasp
from .geometry import HandGeometry, load_geometry
from .grasp import GraspChoice
from .infra.errors import ConfigError
from .infra.paths import resolve_config
from .names import HAND_PARTICLES, JOINTS, OBJECT_INDEX, PARTICLES
from .scenario import Scenario

GRAVITY = 9.8  # m/s², along −y

# Particle type codes, the paper's particle types.
PARTICLE_TYPES: tuple[str, ...] = ("palm", "proximal", "intermediate", "distal", "object")
PTYPE = np.array(
    [
        0 if n == "palm" else 4 if n == "object" else PARTICLE_TYPES.index(n.rsplit("_", 1)[1])
        for n in PARTICLES
    ],
    dtype=np.int8,
)


@dataclass(frozen=True)
class Param:
    """One per-scenario parameter of the physics: ``value(scenario, geometry)`` gives it."""

    name: str
    shape: tuple[int, ...]
    dtype: str
    unit: str
    doc: str
    value: Callable[[Scenario, HandGeometry], Any]


def _opt3(v) -> tuple[float, float, float]:
    return tuple(v) if v is not None else (np.nan,) * 3


_N = len(PARTICLES)
_H = len(HAND_PARTICLES)
PARAMS: tuple[Param, ...] = (
    # time
    Param("dt", (), "f8", "s", "step of Algorithm 1", lambda sc, g: sc.dt),
    Param("steps", (), "i8", "", "number of steps (duration / dt)", lambda sc, g: sc.steps),
    Param("release_at", (), "f8", "s", "time the fingers open (inf: never)",
          lambda sc, g: np.inf if sc.release_at is None else sc.release_at),
    # particles
    Param("mass", (_N,), "f8", "kg", "palm = hand.palm_mass, phalanges = geometry phalanx_mass, object",
          lambda sc, g: [sc.hand.palm_mass, *[g.phalanx_mass] * (_H - 1), sc.object.mass]),
    Param("radius", (_N,), "f8", "m", "sphere radii",
          lambda sc, g: [*g.sphere_radius, sc.object.radius]),
    Param("eps", (_H,), "f8", "m", "contact gap of each hand particle: epsilon.palm, epsilon.finger",
          lambda sc, g: [sc.epsilon.palm, *[sc.epsilon.finger] * (_H - 1)]),
    Param("reach", (_H,), "f8", "m", "r_i + r_o: centre distance at which hand particle i touches",
          lambda sc, g: [r + sc.object.radius for r in g.sphere_radius]),
    Param("palm_mass", (), "f8", "kg", "m_h, the palm (the paper's 1)", lambda sc, g: sc.hand.palm_mass),
    Param("object_mass", (), "f8", "kg", "m_o", lambda sc, g: sc.object.mass),
    Param("object_radius", (), "f8", "m", "r_o", lambda sc, g: sc.object.radius),
    Param("gravity_y", (), "f8", "m/s²", "gravity along y on the object (−9.8, or 0 with gravity off)",
          lambda sc, g: -GRAVITY if sc.gravity else 0.0),
    # the arm and the hand's motion
    Param("approach_speed", (), "f8", "m/s", "top palm speed while approaching",
          lambda sc, g: sc.hand.approach_speed),
    Param("carry_speed", (), "f8", "m/s", "top palm speed while carrying", lambda sc, g: sc.hand.carry_speed),
    Param("aim_rate", (), "f8", "rad/s", "top palm turning rate", lambda sc, g: sc.hand.aim_rate),
    Param("finger_rate", (), "f8", "rad/s", "finger closing/opening rate", lambda sc, g: sc.hand.finger_rate),
    Param("lift_force", (), "f8", "N", "the arm's force once the grasp has closed (the paper's handF); "
          "with lift_force: auto, hand.max_force (what caps every arm force)",
          lambda sc, g: sc.hand.max_force if sc.hand.lift_force == "auto" else sc.hand.lift_force),
    Param("lift_auto", (), "?", "", "hand.lift_force: auto (the arm finds the force, sim.forces.auto_lift)",
          lambda sc, g: sc.hand.lift_force == "auto"),
    Param("lift_height", (), "f8", "m", "palm rise that ends the lift phase",
          lambda sc, g: sc.hand.lift_height),
    Param("carry_to", (3,), "f8", "m", "where to carry the object after the lift (nan: hover)",
          lambda sc, g: _opt3(sc.hand.carry_to)),
    Param("rotation_paper", (), "?", "", "rotation: paper (Algorithm 4 as written)",
          lambda sc, g: sc.rotation == "paper"),
    Param("start_pos", (3,), "f8", "m", "palm centre at t = 0", lambda sc, g: sc.hand.start_position),
    Param("start_euler", (3,), "f8", "rad", "palm_rx, palm_ry, palm_rz at t = 0",
          lambda sc, g: sc.hand.start_rotation),
    Param("object_start", (3,), "f8", "m", "object centre at t = 0", lambda sc, g: sc.object.position),
    Param("speed_bound", (), "f8", "m/s", "bound on a phalanx's speed relative to the palm centre",
          lambda sc, g: (sc.hand.finger_rate + sc.hand.aim_rate) * g.extent),
    # the ground
    Param("ground_paper", (), "?", "", "ground: paper (spring off at first hand contact)",
          lambda sc, g: sc.ground == "paper"),
    Param("spring_k", (), "f8", "N/m", "ground spring stiffness", lambda sc, g: sc.ground_spring.k),
    Param("spring_damping", (), "f8", "N·s/m", "ground spring damping",
          lambda sc, g: sc.ground_spring.damping),
    Param("ground_friction", (), "f8", "", "Coulomb coefficient of the ground under the object",
          lambda sc, g: sc.ground_spring.friction),
    # hand geometry, palm frame (see sim.geometry); (finger, phalanx) slots
    Param("knuckle", (5, 3), "f8", "m", "each finger's knuckle", lambda sc, g: g.base),
    Param("base_rotation", (5, 3, 3), "f8", "", "finger base frames (columns: x, y, z axes)",
          lambda sc, g: g.base_rotation),
    Param("length", (5, 3), "f8", "m", "bone lengths", lambda sc, g: g.length),
    Param("ell", (5, 3), "f8", "m", "particle offset along its bone (particle_at · length)",
          lambda sc, g: g.particle_at * g.length),
    Param("slot_radius", (5, 3), "f8", "m", "phalanx sphere radii (0 in the missing slot)",
          lambda sc, g: g.radius),
    Param("joint_min", (19,), "f8", "rad", "finger joint lower limits", lambda sc, g: g.joint_min),
    Param("joint_max", (19,), "f8", "rad", "finger joint upper limits", lambda sc, g: g.joint_max),
    Param("joint_rest", (19,), "f8", "rad", "open pose", lambda sc, g: g.joint_rest),
    Param("start_fingers", (19,), "f8", "rad", "finger joints at t = 0 (open; a recording: its first frame)",
          lambda sc, g: g.joint_rest),
    # the grasp the object gets (sim.grasp): set by build_model from the hand's closing path, after
    # the geometry fields above (it runs the chain's forward kinematics)
    Param("pinch", (), "?", "", "the grasp is a pinch (hand.grasp, or auto below the switch radius)",
          lambda sc, g: False),
    Param("pinch_point", (3,), "f8", "m", "palm frame: where a pinch holds the object's centre",
          lambda sc, g: (np.nan,) * 3),
    # a recording in place of the planner (sim.motion.source; the start pose is its first frame)
    Param("motion", (), "?", "", "the hand follows a recording (motion.file)",
          lambda sc, g: sc.motion.file is not None),
    Param("track_speed", (), "f8", "m/s", "top palm speed of the arm following a recording",
          lambda sc, g: sc.motion.max_speed),
)  # fmt: skip

PARAM_DTYPE = np.dtype([(p.name, p.dtype, p.shape) for p in PARAMS], align=True)


@dataclass(frozen=True, eq=False)
class Model:
    """Static parameters of B scenarios: ``par`` ``(B,)`` records (fields: ``PARAMS``).

    A field over the batch reads as an attribute: ``model.dt`` ``(B,)``, ``model.radius`` ``(B, 16)``.
    """

    scenarios: tuple[Scenario, ...]
    par: np.recarray
    motion: np.ndarray | None = None  # (S, B, 25): row k is the pose to follow at step k (None: no recording)
    motion_warnings: tuple[str, ...] = ()
    grasps: tuple[GraspChoice, ...] = ()  # each scenario's grasp and why (sim.grasp)

    @property
    def batch(self) -> int:
        return len(self.scenarios)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(sc.name for sc in self.scenarios)

    def __getattr__(self, name: str) -> Any:
        if name in PARAM_DTYPE.names:
            return np.asarray(self.par[name])
        raise AttributeError(f"Model has no field or parameter {name!r}")


def build_model(scenarios: Scenario | Sequence[Scenario]) -> Model:
    """Static records for a batch of scenarios (one scenario -> a batch of one).

    Raises ConfigError (key ``object.position``, at the scenario's file:line) if the object starts
    overlapping a hand sphere, and ConfigError for a bad geometry file (at its file:line).
    """
    if isinstance(scenarios, Scenario):
        scenarios = [scenarios]
    scenarios = tuple(scenarios)
    if not scenarios:
        raise ValueError("build_model needs at least one scenario")
    by_name: dict[str, HandGeometry] = {}
    geoms = []
    for sc in scenarios:
        if sc.hand.geometry not in by_name:
            by_name[sc.hand.geometry] = scenario_geometry(sc)
        geoms.append(by_name[sc.hand.geometry])
    par = _records(scenarios, geoms)
    grasps = _grasps(scenarios, par)
    motion, warnings = _motions(scenarios, geoms, par)
    model = Model(scenarios, par, motion, warnings, grasps)
    _check_start_overlap(model)
    return model


def _records(scenarios, geoms) -> np.recarray:
    par = np.recarray(len(scenarios), dtype=PARAM_DTYPE)
    for p in PARAMS:  # a column at a time (a big batch builds in milliseconds)
        par[p.name] = np.array([p.value(sc, g) for sc, g in zip(scenarios, geoms, strict=True)])
    return par


def grasp_choice(scenario: Scenario) -> GraspChoice:
    """The grasp ``scenario`` gets (as :func:`build_model` chooses it), without building its model (a
    recording is not read)."""
    return _grasps([scenario], _records([scenario], [scenario_geometry(scenario)]))[0]


def _grasps(scenarios, par) -> tuple[GraspChoice, ...]:
    """Each scenario's grasp (``sim.grasp.choose``), into ``par.pinch`` and ``par.pinch_point``. A
    hand's closing path is computed once per geometry, a choice once per (geometry, grasp, radius)."""
    hands: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}  # path, sphere radii, switch radius
    chosen: dict[tuple, GraspChoice] = {}
    out = []
    for b, sc in enumerate(scenarios):
        key = (sc.hand.geometry, sc.hand.grasp, sc.object.radius)
        choice = chosen.get(key)
        if choice is None:
            if sc.hand.geometry not in hands:
                path, spheres = grasp.closing_path(par[b]), np.array(par.radius[b, : len(HAND_PARTICLES)])
                hands[sc.hand.geometry] = path, spheres, grasp.switch_radius(path, spheres)
            choice = chosen[key] = grasp.choose(sc.hand.grasp, sc.object.radius, *hands[sc.hand.geometry])
        par.pinch[b] = choice.kind == "pinch"
        par.pinch_point[b] = choice.pinch_point
        out.append(choice)
    return tuple(out)


def _motions(scenarios, geoms, par) -> tuple[np.ndarray | None, tuple[str, ...]]:
    """The recordings of the scenarios that have one, as the poses to follow, ``(S, B, 25)``: row k is
    the pose at t = (k + 1)·dt, the one step k moves toward (the scenarios without one: zeros). A
    recording's first frame becomes its scenario's start pose (``start_pos``, ``start_euler``,
    ``start_fingers``)."""
    if all(sc.motion.file in (None, LIVE) for sc in scenarios):
        return None, ()
    from .kinematics import FINGER_Q0
    from .motion.source import load_motion

    rows = max(sc.steps for sc in scenarios)
    out = np.zeros((rows, len(scenarios), len(JOINTS)))
    warnings: list[str] = []
    read: dict[tuple, Any] = {}  # a sweep's scenarios often share one recording: read it once
    for b, (sc, g) in enumerate(zip(scenarios, geoms, strict=True)):
        if sc.motion.file in (None, LIVE):
            continue
        h = sc.hand
        key = (
            sc.motion,
            sc.where("motion.file"),
            sc.dt,
            sc.steps,
            h.geometry,
            h.start_position,
            h.start_rotation,
        )
        m = read.get(key)
        if m is None:
            m = read[key] = load_motion(sc, g)
        warnings += [w for w in m.warnings if w not in warnings]
        out[: sc.steps, b] = m.q[1:]
        out[sc.steps :, b] = m.q[-1]
        par.start_pos[b], par.start_euler[b], par.start_fingers[b] = (
            m.q[0, :3],
            m.q[0, 3:FINGER_Q0],
            m.q[0, FINGER_Q0:],
        )
    return out, tuple(warnings)


LIVE = "-"  # motion.file of a recording that arrives as the run goes (sim.motion.stream)


def set_start_pose(model: Model, b: int, q: np.ndarray, source: str) -> None:
    """Scenario ``b`` starts at the joints ``q`` (25,), the first frame of a live recording read from
    ``source``, before its Simulation is made. Raises ConfigError if the hand would start overlapping
    the object."""
    from .kinematics import FINGER_Q0

    par = model.par
    par.start_pos[b], par.start_euler[b], par.start_fingers[b] = q[:3], q[3:FINGER_Q0], q[FINGER_Q0:]
    _check_start_overlap(model, live=source)


def scenario_geometry(sc: Scenario) -> HandGeometry:
    """The hand geometry a scenario names (``hand.geometry``); ConfigError if there is none."""
    path = resolve_config(sc.hand.geometry, "geometry")
    if not Path(path).is_file():
        raise ConfigError(
            f"no geometry file {sc.hand.geometry!r} (neither a file nor a name under config/geometry/)",
            key="hand.geometry",
            where=sc.where("hand.geometry"),
        )
    return load_geometry(path)


def _check_start_overlap(model: Model, live: str | None = None) -> None:
    """ConfigError if a scenario's hand starts overlapping its object: named at ``object.position``,
    or, where the start pose is a recording's first frame, at the recording (``live``: a stream's
    source)."""
    from .kinematics import euler_to_matrix, forward_kinematics

    hand = forward_kinematics(model, model.start_pos, euler_to_matrix(model.start_euler), model.start_fingers)
    dist = np.linalg.norm(hand - model.object_start[:, None, :], axis=-1)
    gap = dist - model.reach
    for b in np.flatnonzero((gap < 0).any(axis=1)):
        i = int(np.argmin(gap[b]))
        sc = model.scenarios[b]
        overlap = (
            f"the object (radius {sc.object.radius} m at {list(sc.object.position)}) starts overlapping the "
            f"hand's {HAND_PARTICLES[i]} sphere by {-gap[b, i] * 1000:.1f} mm"
        )
        if live is not None or sc.motion.file is not None:
            raise ConfigError(
                f"the recording's first frame puts the hand into the object ({overlap}); start the recording "
                "with the hand away from it, or move it with motion.origin",
                where=live or sc.motion.file,
            )
        raise ConfigError(
            f"{overlap}; move it away from the hand", key="object.position",
            where=sc.where("object.position"),
        )  # fmt: skip


__all__ = [
    "GRAVITY",
    "OBJECT_INDEX",
    "PARAMS",
    "PARAM_DTYPE",
    "PARTICLE_TYPES",
    "PTYPE",
    "Model",
    "build_model",
]
