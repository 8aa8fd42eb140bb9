"""Scenarios: the paper's evaluation parameters plus ours, read from YAML and ``--set`` overrides.

A scenario file under ``config/scenarios/`` holds any subset of the keys in ``SCHEMA``; the rest take
the defaults below. Keys are dotted paths (``object.mass``), the same in YAML (nested) and on the
command line (``--set object.mass=2``). Units are SI: m, kg, s, N, rad, rad/s.

Everything is validated at once and reported with ``file:line: key: problem``.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .infra.errors import ConfigError, MultipleConfigError
from .infra.paths import resolve_config
from .infra.yamlio import Locations, load_yaml, parse_override

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Field:
    """One scenario key: its kind, default, and a check that returns an error message or None."""

    kind: str  # "float", "int", "bool", "str", "vec3", "vec3?", "float?", "choice", "float|auto"
    default: Any
    doc: str
    choices: tuple[str, ...] = ()
    check: Callable[[Any], str | None] | None = None


MOTION_FORMATS = ("auto", "joints", "landmarks", "bvh")


def _positive(v: Any) -> str | None:
    return None if v > 0 else f"must be > 0, got {v}"


MAX_DT = 0.05  # s: half the arm's carry time constant (sim.forces.CARRY_TIME_CONSTANT, 0.1 s)


def _step(v: Any) -> str | None:
    if not v > 0:
        return f"must be > 0, got {v}"
    if v > MAX_DT:
        return (
            f"must be at most {MAX_DT} s (explicit Euler overshoots the arm's 0.1 s controllers above it), "
            f"got {v}"
        )
    return None


def _non_negative(v: Any) -> str | None:
    return None if v >= 0 else f"must be >= 0, got {v}"


SCHEMA: dict[str, Field] = {
    "name": Field("str", "default", "A label for logs and sweep tables."),
    "dt": Field("float", 0.01, "Time step of Algorithm 1 (s). The paper uses 0.01.", check=_step),
    "duration": Field("float", 6.0, "Simulated time (s).", check=_positive),
    "gravity": Field("bool", True, "The paper's gravity toggle (9.8 m/s² along -y)."),
    "rotation": Field(
        "choice",
        "aim",
        "How the palm turns to the object: shortest arc ('aim') or Algorithm 4 as written ('paper').",
        choices=("aim", "paper"),
    ),
    "ground": Field(
        "choice",
        "support",
        "'support' keeps the ground spring under the object during the grasp; "
        "'paper' switches it off at first hand contact.",
        choices=("support", "paper"),
    ),
    "release_at": Field(
        "float?", None, "Time (s) the fingers open, or null for no release.", check=_non_negative
    ),
    "object.position": Field("vec3", (0.0, 0.04, 0.30), "Object centre at t=0 (m)."),
    "object.mass": Field("float", 0.5, "Object mass (kg).", check=_positive),
    "object.radius": Field("float", 0.04, "Object sphere radius (m).", check=_positive),
    "hand.geometry": Field(
        "str", "human_right", "Hand geometry file: a path, or a name under config/geometry/."
    ),
    "hand.start_position": Field("vec3", (0.0, 0.15, 0.0), "Palm centre at t=0 (m)."),
    "hand.start_rotation": Field("vec3", (0.0, 0.0, 0.0), "palm_rx, palm_ry, palm_rz at t=0 (rad)."),
    "hand.palm_mass": Field("float", 1.0, "Palm particle mass m_h (kg); the paper uses 1.", check=_positive),
    "hand.grasp": Field(
        "choice",
        "auto",
        "The grasp: 'power' (the palm against the object, every finger around it), 'pinch' (the palm "
        "stopped short, the thumb tip against the index and middle tips), or 'auto': a pinch for an "
        "object smaller than the hand's power grasp closes on (from the hand geometry, sim.grasp).",
        choices=("auto", "power", "pinch"),
    ),
    "hand.lift_force": Field(
        "float|auto",
        12.0,
        "The arm's lift force once the grasp has closed (N): "
        "the paper's 'force of the hand once it has the object in its grasp'; 'auto': the arm finds it "
        "(it ramps up until the object rises with the hand, then lifts at a set acceleration), at most "
        "hand.max_force.",
        check=_non_negative,
    ),
    "hand.max_force": Field(
        "float",
        25.0,
        "The most the arm can push (N), with hand.lift_force: auto: a hobby arm's, about 2.5 kg of "
        "payload (the weightless palm included).",
        check=_positive,
    ),
    "hand.lift_height": Field(
        "float", 0.10, "How far the palm rises before the lift phase ends (m).", check=_positive
    ),
    "hand.carry_to": Field("vec3?", None, "Where the hand carries the object after the lift (m), or null."),
    "hand.approach_speed": Field("float", 0.25, "Top palm speed while approaching (m/s).", check=_positive),
    "hand.carry_speed": Field("float", 0.20, "Top palm speed while carrying (m/s).", check=_positive),
    "hand.aim_rate": Field(
        "float",
        math.radians(100.0),
        "Top palm turning rate (rad/s); 100°/s at dt=0.01 is the paper's 1° per step.",
        check=_positive,
    ),
    "hand.finger_rate": Field("float", 2.0, "Finger joint closing/opening rate (rad/s).", check=_positive),
    "epsilon.palm": Field(
        "float", 0.001, "Contact gap for the palm (m), Algorithm 5's palm epsilon.", check=_positive
    ),
    "epsilon.finger": Field(
        "float",
        0.0005,
        "Contact gap for the phalanges (m), smaller than the palm's as in Algorithm 5.",
        check=_positive,
    ),
    "ground_spring.k": Field(
        "float", 1000.0, "Ground spring stiffness (N/m), the paper's 1000.", check=_positive
    ),
    "ground_spring.damping": Field(
        "float", 20.0, "Ground spring damping (N·s/m), the paper's 20.", check=_non_negative
    ),
    "ground_spring.friction": Field(
        "float",
        0.5,
        "Coulomb friction coefficient between the ground and the object (0: the paper's frictionless "
        "ground, on which a touched object slides away).",
        check=_non_negative,
    ),
    "motion.file": Field(
        "str?",
        None,
        "A recorded hand that moves in place of the planner (docs/motion.md): a joint CSV, MediaPipe "
        "landmarks (.json, .jsonl, .csv) or a BVH; a path, or a name under config/motion/. "
        "null: the planner.",
    ),
    "motion.format": Field(
        "choice",
        "auto",
        "What the file holds: 'auto' (by its suffix and header), 'joints', 'landmarks' or 'bvh'.",
        choices=MOTION_FORMATS,
    ),
    "motion.frame": Field(
        "choice",
        "world",
        "The recording's frame: 'world' (the simulation's: y up, metres) or 'camera' (MediaPipe's world "
        "landmarks: y down, z away from the camera; turned into the world's).",
        choices=("world", "camera"),
    ),
    "motion.origin": Field("vec3", (0.0, 0.0, 0.0), "Added to the recording's palm positions (m)."),
    "motion.cutoff_hz": Field(
        "float",
        2.5,
        "Cut-off of the zero-lag low-pass on captured landmarks (Hz); 0: no filter.",
        check=_non_negative,
    ),
    "motion.max_gap": Field(
        "float",
        0.1,
        "Longest gap in a recording that is interpolated (s); a longer one holds the last pose and "
        "is reported.",
        check=_non_negative,
    ),
    "motion.bvh_map": Field(
        "str?",
        None,
        "A BVH's bone-name map: a path, or a name under config/motion/bvh_maps/ (null: FILE.map.yaml "
        "beside the BVH, else the shipped map whose bones it has).",
    ),
    "motion.max_speed": Field(
        "float", 0.5, "Top palm speed of the arm following the recording (m/s).", check=_positive
    ),
}


@dataclass(frozen=True)
class ObjectSpec:
    position: Vec3
    mass: float
    radius: float


@dataclass(frozen=True)
class HandSpec:
    geometry: str
    start_position: Vec3
    start_rotation: Vec3
    palm_mass: float
    grasp: str  # "auto", "power" or "pinch"
    lift_force: float | str  # N, or "auto"
    max_force: float
    lift_height: float
    carry_to: Vec3 | None
    approach_speed: float
    carry_speed: float
    aim_rate: float
    finger_rate: float


@dataclass(frozen=True)
class Epsilon:
    palm: float
    finger: float


@dataclass(frozen=True)
class GroundSpring:
    k: float
    damping: float
    friction: float


@dataclass(frozen=True)
class MotionSpec:
    """A recording that drives the hand (``file`` None: the planner does)."""

    file: str | None
    format: str
    frame: str
    origin: Vec3
    cutoff_hz: float
    max_gap: float
    bvh_map: str | None
    max_speed: float


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``source`` maps each key to where its value came from."""

    name: str
    dt: float
    duration: float
    gravity: bool
    rotation: str
    ground: str
    release_at: float | None
    object: ObjectSpec
    hand: HandSpec
    epsilon: Epsilon
    ground_spring: GroundSpring
    motion: MotionSpec
    source: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)

    def flat(self) -> dict[str, Any]:
        """The scenario as ``{dotted key: value}`` (JSON-friendly: tuples become lists)."""
        out: dict[str, Any] = {}
        for key in SCHEMA:
            value: Any = self
            for part in key.split("."):
                value = getattr(value, part)
            out[key] = list(value) if isinstance(value, tuple) else value
        return out

    def where(self, key: str) -> str:
        """``file:line`` (or ``--set``, or ``default``) of a key, for error messages."""
        return self.source.get(key, "default")

    @property
    def steps(self) -> int:
        return round(self.duration / self.dt)


def _coerce(key: str, spec: Field, value: Any) -> Any:
    """Convert a raw YAML value to the field's kind, or raise ConfigError (without location)."""
    kind = spec.kind
    if kind == "float|auto":
        if value == "auto":
            return value
        if isinstance(value, str):
            raise ConfigError(f"expected a number (N) or auto, got {value!r}", key=key)
        kind = "float"
    if kind.endswith("?"):
        if value is None:
            return None
        kind = kind[:-1]
    if kind == "bool":
        if isinstance(value, bool):
            return value
        raise ConfigError(f"expected true or false, got {value!r}", key=key)
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"expected a number, got {value!r}", key=key)
        if not math.isfinite(value):
            raise ConfigError(f"expected a finite number, got {value!r}", key=key)
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"expected an integer, got {value!r}", key=key)
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ConfigError(f"expected a string, got {value!r}", key=key)
        return value
    if kind == "choice":
        if value not in spec.choices:
            raise ConfigError(f"expected one of {', '.join(spec.choices)}; got {value!r}", key=key)
        return value
    if kind == "vec3":
        ok = (
            isinstance(value, (list, tuple))
            and len(value) == 3
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            and all(math.isfinite(v) for v in value)
        )
        if not ok:
            raise ConfigError(f"expected [x, y, z] (three numbers), got {value!r}", key=key)
        return tuple(float(v) for v in value)
    raise AssertionError(f"unknown field kind {kind}")


def _flatten(data: Any, prefix: str, out: dict[str, Any]) -> None:
    """Nested mappings -> dotted keys; stops at keys the schema names (their values may be lists)."""
    if isinstance(data, Mapping) and prefix not in SCHEMA:
        for k, v in data.items():
            _flatten(v, f"{prefix}.{k}" if prefix else str(k), out)
    else:
        out[prefix] = data


def _unknown_key_error(key: str, where: str) -> ConfigError:
    close = [k for k in SCHEMA if k.split(".")[-1] == key.split(".")[-1] or k.startswith(key + ".")]
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    return ConfigError(f"unknown key{hint}", key=key, where=where)


def build_scenario(
    layers: Iterable[tuple[Mapping[str, Any], Callable[[str], str]]],
) -> Scenario:
    """Merge layers of ``({dotted key: raw value}, where(key))`` over the defaults and validate."""
    raw: dict[str, Any] = {}
    source: dict[str, str] = {}
    errors: list[ConfigError] = []
    for values, where in layers:
        for key, value in values.items():
            if key not in SCHEMA:
                errors.append(_unknown_key_error(key, where(key)))
                continue
            raw[key] = value
            source[key] = where(key)
    values: dict[str, Any] = {}
    for key, spec in SCHEMA.items():
        if key not in raw:
            values[key] = spec.default
            continue
        try:
            value = _coerce(key, spec, raw[key])
            problem = spec.check(value) if (spec.check and value is not None and value != "auto") else None
            if problem:
                raise ConfigError(problem, key=key)
            values[key] = value
        except ConfigError as err:
            errors.append(ConfigError(str(err).partition(": ")[2], key=key, where=source[key]))
    if not errors:
        errors.extend(_cross_checks(values, source))
    if errors:
        raise errors[0] if len(errors) == 1 else MultipleConfigError(errors)

    def group(prefix: str) -> dict[str, Any]:
        return {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(prefix + ".")}

    return Scenario(
        name=values["name"],
        dt=values["dt"],
        duration=values["duration"],
        gravity=values["gravity"],
        rotation=values["rotation"],
        ground=values["ground"],
        release_at=values["release_at"],
        object=ObjectSpec(**group("object")),
        hand=HandSpec(**group("hand")),
        epsilon=Epsilon(**group("epsilon")),
        ground_spring=GroundSpring(**group("ground_spring")),
        motion=MotionSpec(**group("motion")),
        source=source,
    )


def load_scenario(path: str | Path | None = None, overrides: Iterable[str] = ()) -> Scenario:
    """Load a scenario file (default: the shipped ``default.yaml``) and apply ``key=value`` overrides.

    ``path`` may be a file path or the name of a shipped scenario (``small_object``).
    """
    layers: list[tuple[Mapping[str, Any], Callable[[str], str]]] = []
    resolved = resolve_config(path if path is not None else "default", "scenarios")
    data, loc = load_yaml(resolved)
    if not isinstance(data, Mapping):
        raise ConfigError("a scenario file must be a mapping of keys to values", where=str(resolved))
    flat: dict[str, Any] = {}
    _flatten(data, "", flat)
    flat.pop("", None)
    layers.append((flat, _where_in(loc)))
    layers.append((parse_overrides(overrides), lambda key: "--set"))
    scenario = build_scenario(layers)
    if "name" not in scenario.source:
        scenario = _renamed(scenario, Path(resolved).stem)
    return scenario


def parse_overrides(overrides: Iterable[str]) -> dict[str, Any]:
    """``["object.mass=2", ...]`` -> ``{"object.mass": 2}``."""
    out: dict[str, Any] = {}
    for text in overrides:
        key, value = parse_override(text)
        out[key] = value
    return out


def with_overrides(scenario: Scenario, values: Mapping[str, Any], where: str = "--set") -> Scenario:
    """A copy of ``scenario`` with some keys replaced (validated like a file)."""
    base = scenario.flat()
    layers = [(base, lambda key: scenario.where(key)), (dict(values), lambda key: where)]
    return build_scenario(layers)


def _palm_radius(geometry: str) -> float | None:
    """The palm sphere's radius from the hand geometry, or None if the file cannot be read (building
    the model reports that, at its file:line). Remembered per name and working directory: a sweep
    builds thousands of scenarios of one hand, and finding and checking the file was a third of a
    sweep chunk's time (the model still reads the file itself, by path and modification time)."""
    return _palm_radius_in(geometry, os.getcwd())


@functools.lru_cache(maxsize=64)
def _palm_radius_in(geometry: str, cwd: str) -> float | None:
    from .geometry import load_geometry

    try:
        return float(load_geometry(geometry).palm_radius)
    except ConfigError:
        return None


def _cross_checks(values: Mapping[str, Any], source: Mapping[str, str]) -> list[ConfigError]:
    """Checks that involve more than one key: what cannot be a scenario (an object or a hand that
    starts below the ground, a carry target inside it) is refused before anything runs."""
    errors = []
    palm = _palm_radius(values["hand.geometry"])
    radius = values["object.radius"]
    if palm is not None:
        key = "hand.start_position"
        y = values[key][1]
        if y < palm - 1e-9:
            errors.append(
                ConfigError(
                    f"the hand starts below the ground (palm centre y={y} < palm radius {palm})",
                    key=key,
                    where=source.get(key, "default"),
                )
            )
        key = "hand.carry_to"
        target = values[key]
        floor = max(palm, radius)
        if target is not None and target[1] < floor - 1e-9:
            errors.append(
                ConfigError(
                    f"the carry target is inside the ground (y={target[1]} < {floor}: the palm, radius "
                    f"{palm}, and the object it holds beside it, radius {radius}, must stay above y=0)",
                    key=key,
                    where=source.get(key, "default"),
                )
            )
    if values["object.position"][1] < values["object.radius"] - 1e-9 and values["gravity"]:
        key = "object.position"
        errors.append(
            ConfigError(
                f"object starts below the ground (y={values[key][1]} < radius {values['object.radius']})",
                key=key,
                where=source.get(key, "default"),
            )
        )
    return errors


def _where_in(loc: Locations) -> Callable[[str], str]:
    return loc.where


def _renamed(scenario: Scenario, name: str) -> Scenario:
    from dataclasses import replace

    return replace(scenario, name=name)
