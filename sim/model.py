"""The static side of a simulation: a batch of B scenarios turned into arrays (brax's ``System``).

``build_model(scenarios)`` reads each scenario's hand geometry and parameters once; the step never
looks at a ``Scenario`` again. Every per-scenario quantity has a leading batch axis ``B``; per-particle
arrays follow ``names.PARTICLES`` (15 hand particles, then the object at index 15).

World frame: y up, the ground is the plane y = 0, SI units (m, kg, s, N, rad). Gravity is 9.8 m/s²
along −y when ``scenario.gravity`` is true, else 0. The hand is weightless (the arm holds it): gravity
acts on the object only.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import HandGeometry, load_geometry
from .infra.errors import ConfigError
from .infra.paths import resolve_config
from .kinematics import ABDUCTION_INDEX, euler_to_matrix, finger_frames, slot_flexion
from .names import HAND_PARTICLES, OBJECT_INDEX, PARTICLES
from .scenario import Scenario

GRAVITY = 9.8  # m/s², along −y

# Row blocks of Model.finger_lf, per (row, scenario, finger): knuckle (3 components), the finger
# frame's x, y, z axes at the rest abduction (3 × 3 components), (r + r_o)², (r + r_o + 1 µm)², bone
# length, particle offset, flexion upper limit (3 levels each), rest abduction, finger_step and its
# cos and sin (1 each).
LF_BASE, LF_FRAME, LF_REACH2, LF_TOUCH2, LF_LENGTH, LF_ELL, LF_UPPER = (
    slice(a, a + n) for a, n in ((0, 3), (3, 9), (12, 3), (15, 3), (18, 3), (21, 3), (24, 3))
)
LF_ABD, LF_DELTA, LF_COS, LF_SIN = 27, 28, 29, 30
FINGER_ROWS = 31

# Particle type codes (``Model.ptype``), the paper's particle types.
PARTICLE_TYPES: tuple[str, ...] = ("palm", "proximal", "intermediate", "distal", "object")
PALM, PROXIMAL, INTERMEDIATE, DISTAL, OBJECT = range(5)


def _type_of(name: str) -> int:
    if name == "palm":
        return PALM
    if name == "object":
        return OBJECT
    return PARTICLE_TYPES.index(name.rsplit("_", 1)[1])


PTYPE = np.array([_type_of(n) for n in PARTICLES], dtype=np.int8)


@dataclass(frozen=True, eq=False)
class Model:
    """Static parameters of B scenarios. Shapes in the comments; units SI."""

    scenarios: tuple[Scenario, ...]
    names: tuple[str, ...]  # (B,) scenario names
    batch: int  # B
    dt: np.ndarray  # (B,) s
    steps: np.ndarray  # (B,) int, number of steps (duration / dt)
    gravity: np.ndarray  # (B, 3) gravitational acceleration, m/s² ((0, −9.8, 0) or 0)
    mass: np.ndarray  # (B, 16) kg: palm = hand.palm_mass, phalanges = geometry phalanx_mass, object
    radius: np.ndarray  # (B, 16) m
    ptype: np.ndarray  # (16,) int8 codes into PARTICLE_TYPES
    eps: np.ndarray  # (B, 15) contact gap of each hand particle (m): epsilon.palm, epsilon.finger
    # geometry (palm frame; see sim.geometry)
    base: np.ndarray  # (B, 5, 3) knuckles (m)
    base_rotation: np.ndarray  # (B, 5, 3, 3)
    length: np.ndarray  # (B, 5, 3) bone lengths (m)
    particle_at: np.ndarray  # (B, 5, 3) fraction along the bone
    slot_valid: np.ndarray  # (15,) bool: which (finger, phalanx) slots are particles (thumb has no distal)
    ell: np.ndarray  # (B, 5, 3) particle offset along its bone, particle_at · length (m)
    slot_radius: np.ndarray  # (B, 5, 3) particle radii per slot (m; 0 for the missing slot)
    slot_upper: np.ndarray  # (B, 5, 3) flexion upper limit per slot (rad; 0 for the missing slot)
    joint_min: np.ndarray  # (B, 19) finger joint limits (rad), names.FINGER_JOINTS order
    joint_max: np.ndarray  # (B, 19)
    joint_rest: np.ndarray  # (B, 19) open pose (rad)
    # motion parameters
    approach_speed: np.ndarray  # (B,) m/s
    carry_speed: np.ndarray  # (B,) m/s
    aim_rate: np.ndarray  # (B,) rad/s
    finger_rate: np.ndarray  # (B,) rad/s
    lift_force: np.ndarray  # (B,) N
    lift_height: np.ndarray  # (B,) m
    carry_to: np.ndarray  # (B, 3) m (nan where not set)
    has_carry: np.ndarray  # (B,) bool
    release_at: np.ndarray  # (B,) s (inf where not set)
    rotation_paper: np.ndarray  # (B,) bool: rotation == "paper"
    ground_paper: np.ndarray  # (B,) bool: ground == "paper"
    spring_k: np.ndarray  # (B,) N/m
    spring_damping: np.ndarray  # (B,) N·s/m
    ground_friction: np.ndarray  # (B,) Coulomb coefficient of the ground under the object
    start_pos: np.ndarray  # (B, 3) palm centre at t = 0 (m)
    start_euler: np.ndarray  # (B, 3) palm_rx, palm_ry, palm_rz at t = 0 (rad)
    start_rot: np.ndarray  # (B, 3, 3)
    start_forward: np.ndarray  # (B, 3) the palm's forward axis at t = 0 (Algorithm 4's vector a)
    object_start: np.ndarray  # (B, 3) m
    # derived, for the step
    palm_mass: np.ndarray  # (B,) kg, m_h
    object_mass: np.ndarray  # (B,) kg, m_o
    total_mass: np.ndarray  # (B,) kg, m_h + m_o
    object_radius: np.ndarray  # (B,) m
    reach: np.ndarray  # (B, 15) r_i + r_o: centre distance at which hand particle i touches the object (m)
    speed_bound: np.ndarray  # (B,) m/s: bound on a phalanx's speed relative to the palm centre
    eps_max: np.ndarray  # (B,) the larger of the two epsilons (m)
    finger_step: np.ndarray  # (B,) rad, finger_rate · dt
    finger_step_cos: np.ndarray  # (B,)
    finger_step_sin: np.ndarray  # (B,)
    aim_step: np.ndarray  # (B,) rad, aim_rate · dt
    inv_dt: np.ndarray  # (B,) 1/dt
    dt_palm_mass: np.ndarray  # (B,) dt / m_h
    dt_object_mass: np.ndarray  # (B,) dt / m_o
    weight_c: np.ndarray  # (3, B) N, gravity on the object, component-first
    # level-first (phalanx level, B, finger) and component-first copies of the geometry, for the step
    base_c: np.ndarray  # (3, B, 5) knuckles, component-first
    base_rot_c: np.ndarray  # (3, 3, B, 5) base frames: [component, column]
    length_lf: np.ndarray  # (3, B, 5)
    ell_lf: np.ndarray  # (3, B, 5)
    reach2_lf: np.ndarray  # (3, B, 5) (r_phalanx + r_o)²; −1 for the missing slot (never touches)
    touch2_lf: np.ndarray  # (3, B, 5) (r_phalanx + r_o + 1 µm)²; −1 for the missing slot
    upper_lf: np.ndarray  # (3, B, 5) flexion upper limits (0 for the missing slot)
    finger_lf: np.ndarray  # (FINGER_ROWS, B, 5) the above packed for sim.fingers (one gather per step)
    any_release: bool  # some scenario has release_at
    any_paper_rotation: bool
    all_paper_rotation: bool
    any_paper_ground: bool

    @property
    def masses(self) -> np.ndarray:
        """Alias of ``mass`` (B, 16) kg."""
        return self.mass

    @property
    def radii(self) -> np.ndarray:
        """Alias of ``radius`` (B, 16) m."""
        return self.radius


def _geometry_arrays(geom: HandGeometry) -> dict[str, np.ndarray]:
    return {
        "base": geom.base,
        "base_rotation": geom.base_rotation,
        "length": geom.length,
        "particle_at": geom.particle_at,
        "ell": geom.particle_at * geom.length,
        "slot_radius": geom.radius,
        "slot_upper": slot_flexion(geom.joint_max[None])[0],
        "joint_min": geom.joint_min,
        "joint_max": geom.joint_max,
        "joint_rest": geom.joint_rest,
    }


def build_model(scenarios: Scenario | Sequence[Scenario]) -> Model:
    """Static arrays for a batch of scenarios (one scenario -> a batch of one).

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
            by_name[sc.hand.geometry] = _load_geometry_for(sc)
        geoms.append(by_name[sc.hand.geometry])
    valid = geoms[0].valid.reshape(-1)
    per_geom = [_geometry_arrays(g) for g in geoms]
    geo = {k: np.stack([d[k] for d in per_geom]).astype(float) for k in per_geom[0]}

    hand_radius = np.stack([np.concatenate([[g.palm_radius], g.radius[g.valid]]) for g in geoms])
    hand_mass = np.stack(
        [
            np.concatenate([[sc.hand.palm_mass], np.full(len(HAND_PARTICLES) - 1, g.phalanx_mass)])
            for sc, g in zip(scenarios, geoms, strict=True)
        ]
    )
    radius = np.concatenate([hand_radius, [[sc.object.radius] for sc in scenarios]], axis=1)
    mass = np.concatenate([hand_mass, [[sc.object.mass] for sc in scenarios]], axis=1)
    eps = np.stack(
        [
            np.concatenate([[sc.epsilon.palm], np.full(len(HAND_PARTICLES) - 1, sc.epsilon.finger)])
            for sc in scenarios
        ]
    )

    def arr(get) -> np.ndarray:
        return np.array([get(sc) for sc in scenarios], dtype=float)

    start_euler = arr(lambda sc: sc.hand.start_rotation)
    start_rot = euler_to_matrix(start_euler)
    # how far a phalanx can be from the palm centre: knuckle distance + finger length + its radius
    extent = np.array(
        [np.max(np.linalg.norm(g.base, axis=1) + g.length.sum(axis=1) + g.radius.max(axis=1)) for g in geoms]
    )
    finger_rate = arr(lambda sc: sc.hand.finger_rate)
    aim_rate = arr(lambda sc: sc.hand.aim_rate)
    rotation_paper = np.array([sc.rotation == "paper" for sc in scenarios])
    dt = arr(lambda sc: sc.dt)
    fields = dict(
        scenarios=scenarios,
        names=tuple(sc.name for sc in scenarios),
        batch=len(scenarios),
        dt=dt,
        steps=np.array([sc.steps for sc in scenarios], dtype=np.int64),
        gravity=np.array([[0.0, -GRAVITY if sc.gravity else 0.0, 0.0] for sc in scenarios]),
        mass=mass,
        radius=radius,
        ptype=PTYPE,
        eps=eps,
        slot_valid=valid,
        approach_speed=arr(lambda sc: sc.hand.approach_speed),
        carry_speed=arr(lambda sc: sc.hand.carry_speed),
        aim_rate=aim_rate,
        finger_rate=finger_rate,
        lift_force=arr(lambda sc: sc.hand.lift_force),
        lift_height=arr(lambda sc: sc.hand.lift_height),
        carry_to=arr(lambda sc: sc.hand.carry_to if sc.hand.carry_to is not None else (np.nan,) * 3),
        has_carry=np.array([sc.hand.carry_to is not None for sc in scenarios]),
        release_at=arr(lambda sc: sc.release_at if sc.release_at is not None else np.inf),
        rotation_paper=rotation_paper,
        ground_paper=np.array([sc.ground == "paper" for sc in scenarios]),
        spring_k=arr(lambda sc: sc.ground_spring.k),
        spring_damping=arr(lambda sc: sc.ground_spring.damping),
        ground_friction=arr(lambda sc: sc.ground_spring.friction),
        start_pos=arr(lambda sc: sc.hand.start_position),
        start_euler=start_euler,
        start_rot=start_rot,
        start_forward=start_rot[:, :, 2].copy(),
        object_start=arr(lambda sc: sc.object.position),
        palm_mass=mass[:, 0].copy(),
        object_mass=mass[:, OBJECT_INDEX].copy(),
        total_mass=mass[:, 0] + mass[:, OBJECT_INDEX],
        object_radius=radius[:, OBJECT_INDEX].copy(),
        reach=radius[:, :OBJECT_INDEX] + radius[:, OBJECT_INDEX, None],
        speed_bound=(finger_rate + aim_rate) * extent,
        eps_max=eps.max(axis=1),
        finger_step=finger_rate * dt,
        finger_step_cos=np.cos(finger_rate * dt),
        finger_step_sin=np.sin(finger_rate * dt),
        aim_step=aim_rate * dt,
        inv_dt=1.0 / dt,
        dt_palm_mass=dt / mass[:, 0],
        dt_object_mass=dt / mass[:, OBJECT_INDEX],
        weight_c=np.array(
            [[0.0, -GRAVITY * sc.object.mass if sc.gravity else 0.0, 0.0] for sc in scenarios]
        ).T.copy(),
        any_release=any(sc.release_at is not None for sc in scenarios),
        any_paper_rotation=bool(rotation_paper.any()),
        all_paper_rotation=bool(rotation_paper.all()),
        any_paper_ground=any(sc.ground == "paper" for sc in scenarios),
        **geo,
    )
    model = Model(**fields, **_level_first(fields))
    _check_start_overlap(model)
    return model


def _level_first(model_fields: dict) -> dict[str, np.ndarray]:
    """The step's level-first / component-first copies of the geometry (see Model)."""
    valid = model_fields["slot_valid"].reshape(5, 3).T[:, None, :]  # (3, 1, 5)

    def lf(a: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(a.transpose(2, 0, 1))

    reach = lf(model_fields["slot_radius"]) + model_fields["object_radius"][None, :, None]
    out = {
        "base_c": lf(model_fields["base"]),
        "base_rot_c": np.ascontiguousarray(model_fields["base_rotation"].transpose(2, 3, 0, 1)),
        "length_lf": lf(model_fields["length"]),
        "ell_lf": lf(model_fields["ell"]),
        "reach2_lf": np.where(valid, reach * reach, -1.0),
        "touch2_lf": np.where(valid, (reach + 1e-6) ** 2, -1.0),
        "upper_lf": lf(model_fields["slot_upper"]),
    }
    rest_abd = model_fields["joint_rest"][:, ABDUCTION_INDEX]  # (B, 5)
    rot = out["base_rot_c"]  # (3 components, 3 columns, B, 5); the same formula as frame_columns
    c, s = np.cos(rest_abd), np.sin(rest_abd)
    x, y = rot[:, 0], rot[:, 1]
    packed = np.empty((FINGER_ROWS, *rest_abd.shape))
    packed[LF_BASE] = out["base_c"]
    packed[LF_FRAME] = np.concatenate([c * x + s * y, c * y - s * x, rot[:, 2]])
    packed[LF_REACH2] = out["reach2_lf"]
    packed[LF_TOUCH2] = out["touch2_lf"]
    packed[LF_LENGTH] = out["length_lf"]
    packed[LF_ELL] = out["ell_lf"]
    packed[LF_UPPER] = out["upper_lf"]
    packed[LF_ABD] = rest_abd
    packed[LF_DELTA] = model_fields["finger_step"][:, None]
    packed[LF_COS] = model_fields["finger_step_cos"][:, None]
    packed[LF_SIN] = model_fields["finger_step_sin"][:, None]
    out["finger_lf"] = packed
    return out


def _load_geometry_for(sc: Scenario) -> HandGeometry:
    path = resolve_config(sc.hand.geometry, "geometry")
    if not Path(path).is_file():
        raise ConfigError(
            f"no geometry file {sc.hand.geometry!r} (neither a file nor a name under config/geometry/)",
            key="hand.geometry",
            where=sc.where("hand.geometry"),
        )
    return load_geometry(path)


def _check_start_overlap(model: Model) -> None:
    from .kinematics import forward_kinematics

    rest = model.joint_rest
    hand = forward_kinematics(model, model.start_pos, model.start_rot, rest)
    dist = np.linalg.norm(hand - model.object_start[:, None, :], axis=-1)
    gap = dist - model.radius[:, :OBJECT_INDEX] - model.object_radius[:, None]
    for b in np.flatnonzero((gap < 0).any(axis=1)):
        i = int(np.argmin(gap[b]))
        sc = model.scenarios[b]
        raise ConfigError(
            f"the object (radius {sc.object.radius} m at {list(sc.object.position)}) starts overlapping the "
            f"hand's {HAND_PARTICLES[i]} sphere by {-gap[b, i] * 1000:.1f} mm; move it away from the hand",
            key="object.position",
            where=sc.where("object.position"),
        )


def rest_finger_frames(model: Model) -> np.ndarray:
    """(B, 5, 3, 3) proximal frames (before flexion) at the rest abduction."""
    return finger_frames(model.base_rotation, model.joint_rest[:, ABDUCTION_INDEX])
