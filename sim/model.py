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

from .errors import ConfigError
from .geometry import HandGeometry, load_geometry
from .kinematics import ABDUCTION_INDEX, euler_to_matrix, finger_frames, planar_matrix
from .names import HAND_PARTICLES, OBJECT_INDEX, PARTICLES
from .paths import resolve_config
from .scenario import Scenario

GRAVITY = 9.8  # m/s², along −y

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
    planar_particle: np.ndarray  # (B, 5, 3, 3) see kinematics.planar_matrix
    planar_joint: np.ndarray  # (B, 5, 3, 3)
    slot_radius: np.ndarray  # (B, 5, 3) particle radii per slot (m; 0 for the missing slot)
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

    @property
    def masses(self) -> np.ndarray:
        """Alias of ``mass`` (B, 16) kg."""
        return self.mass

    @property
    def radii(self) -> np.ndarray:
        """Alias of ``radius`` (B, 16) m."""
        return self.radius

    @property
    def palm_mass(self) -> np.ndarray:
        """(B,) kg, m_h."""
        return self.mass[:, 0]

    @property
    def object_mass(self) -> np.ndarray:
        """(B,) kg, m_o."""
        return self.mass[:, OBJECT_INDEX]

    @property
    def object_radius(self) -> np.ndarray:
        """(B,) m."""
        return self.radius[:, OBJECT_INDEX]


def _geometry_arrays(geom: HandGeometry) -> dict[str, np.ndarray]:
    m_particle, m_joint = planar_matrix(geom.length, geom.particle_at)
    return {
        "base": geom.base,
        "base_rotation": geom.base_rotation,
        "length": geom.length,
        "particle_at": geom.particle_at,
        "planar_particle": m_particle,
        "planar_joint": m_joint,
        "slot_radius": geom.radius,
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
    geoms = [_load_geometry_for(sc) for sc in scenarios]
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
    model = Model(
        scenarios=scenarios,
        names=tuple(sc.name for sc in scenarios),
        batch=len(scenarios),
        dt=arr(lambda sc: sc.dt),
        steps=np.array([sc.steps for sc in scenarios], dtype=np.int64),
        gravity=np.array([[0.0, -GRAVITY if sc.gravity else 0.0, 0.0] for sc in scenarios]),
        mass=mass,
        radius=radius,
        ptype=PTYPE,
        eps=eps,
        slot_valid=valid,
        approach_speed=arr(lambda sc: sc.hand.approach_speed),
        carry_speed=arr(lambda sc: sc.hand.carry_speed),
        aim_rate=arr(lambda sc: sc.hand.aim_rate),
        finger_rate=arr(lambda sc: sc.hand.finger_rate),
        lift_force=arr(lambda sc: sc.hand.lift_force),
        lift_height=arr(lambda sc: sc.hand.lift_height),
        carry_to=arr(lambda sc: sc.hand.carry_to if sc.hand.carry_to is not None else (np.nan,) * 3),
        has_carry=np.array([sc.hand.carry_to is not None for sc in scenarios]),
        release_at=arr(lambda sc: sc.release_at if sc.release_at is not None else np.inf),
        rotation_paper=np.array([sc.rotation == "paper" for sc in scenarios]),
        ground_paper=np.array([sc.ground == "paper" for sc in scenarios]),
        spring_k=arr(lambda sc: sc.ground_spring.k),
        spring_damping=arr(lambda sc: sc.ground_spring.damping),
        ground_friction=arr(lambda sc: sc.ground_spring.friction),
        start_pos=arr(lambda sc: sc.hand.start_position),
        start_euler=start_euler,
        start_rot=start_rot,
        start_forward=start_rot[:, :, 2].copy(),
        object_start=arr(lambda sc: sc.object.position),
        **geo,
    )
    _check_start_overlap(model)
    return model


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
