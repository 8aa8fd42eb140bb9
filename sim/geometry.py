"""Hand geometry: the palm sphere and the five finger chains, read from ``config/geometry/<name>.yaml``.

Frames (right-handed; metres, radians):

- **Palm frame**: origin at the palm sphere's centre. ``+z`` is the palm's *forward* axis, the way the
  open palm faces and toward which the fingers close; ``+y`` is the direction the fingers extend when
  the hand is open; ``+x`` is lateral (``x = y × z``), toward the thumb side for a right hand.
- **Finger base frame**: the knuckle at ``base`` (palm frame), oriented by ``base_rotation``
  (Euler angles ``[rx, ry, rz]``, same convention as the palm: ``R = Ry(ry)·Rx(rx)·Rz(rz)``). In it the
  open finger extends along ``+y``, the flexion axis is ``+x`` and positive flexion curls ``+y`` toward
  ``+z``; abduction (``<finger>_proximal_y``) turns about ``+z``, the axis normal to the palm at the
  finger's base (positive by the right-hand rule, i.e. from ``+y`` toward ``-x``).
- Each phalanx is a bone of ``length`` along its joint frame's ``+y``; its particle (a sphere of
  ``radius``) sits on the bone at ``particle_at`` × length (0.5 = mid-bone, the end effector of the
  paper's Algorithm 2) and the child joint sits at the bone's end.

The thumb is mounted like a finger on the lower edge of the palm, its base frame turned so that it
extends away from the fingers and flexes toward them (opposition). It has no distal phalanx; arrays
indexed ``(finger, phalanx)`` keep a slot for it with ``valid = False``, length 0 and radius 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .infra.errors import ConfigError, MultipleConfigError
from .infra.paths import resolve_config
from .infra.yamlio import Locations, load_yaml
from .kinematics import euler_to_matrix
from .names import FINGER_JOINTS, FINGERS, PHALANGES, finger_phalanges


@dataclass(frozen=True)
class HandGeometry:
    """A hand's static geometry. Arrays indexed ``(finger, phalanx)`` follow ``names.FINGERS`` and
    ``names.PHALANGES``; joint arrays follow ``names.FINGER_JOINTS`` (19 entries)."""

    name: str
    source: str  # the file it was read from
    palm_radius: float  # m
    phalanx_mass: float  # kg, every phalanx particle (the paper's 1 kg)
    base: np.ndarray  # (5, 3) knuckle positions in the palm frame (m)
    base_rotation: np.ndarray  # (5, 3, 3) finger base frames in the palm frame (columns = x, y, z axes)
    length: np.ndarray  # (5, 3) bone lengths (m); 0 for the thumb's missing distal
    radius: np.ndarray  # (5, 3) particle sphere radii (m); 0 for the missing slot
    particle_at: np.ndarray  # (5, 3) particle position along its bone, as a fraction of the length
    valid: np.ndarray  # (5, 3) bool: the slot is a real phalanx
    joint_min: np.ndarray  # (19,) rad
    joint_max: np.ndarray  # (19,) rad
    joint_rest: np.ndarray  # (19,) rad, the open pose

    @cached_property
    def sphere_radius(self) -> tuple[float, ...]:
        """The 15 hand spheres' radii (m): the palm, then the real phalanges in particle order."""
        return (self.palm_radius, *self.radius[self.valid].tolist())

    @cached_property
    def extent(self) -> float:
        """How far a phalanx can be from the palm centre (m): knuckle distance + finger length + its
        radius, for the farthest finger."""
        reach = np.linalg.norm(self.base, axis=1) + self.length.sum(axis=1) + self.radius.max(axis=1)
        return float(np.max(reach))


_FINGER_KEYS = ("base", "base_rotation", *PHALANGES)
_PHALANX_KEYS = ("length", "radius", "particle_at")
_JOINT_KEYS = ("min", "max", "rest")
_TOP_KEYS = ("palm_radius", "phalanx_mass", "fingers", "joints")


class _Reader:
    """Collects every problem of one file, each with its file:line."""

    def __init__(self, loc: Locations):
        self.loc = loc
        self.errors: list[ConfigError] = []

    def fail(self, key: str, message: str) -> None:
        self.errors.append(ConfigError(message, key=key, where=self.loc.where(key)))

    def mapping(self, data: Any, key: str, allowed: tuple[str, ...], required: tuple[str, ...]) -> dict:
        if not isinstance(data, Mapping):
            self.fail(key, f"expected a mapping, got {data!r}")
            return {}
        for k in data:
            if k not in allowed:
                self.fail(
                    f"{key}.{k}" if key else str(k), f"unknown key (expected one of {', '.join(allowed)})"
                )
        for k in required:
            if k not in data:
                self.fail(key or k, f"missing key {k!r}")
        return dict(data)

    def number(self, data: Mapping, key: str, field: str, *, positive: bool = False) -> float:
        full = f"{key}.{field}" if key else field
        value = data.get(field)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            if field in data:
                self.fail(full, f"expected a finite number, got {value!r}")
            return math.nan
        if positive and value <= 0:
            self.fail(full, f"must be > 0, got {value}")
        return float(value)

    def vec3(self, data: Mapping, key: str, field: str) -> np.ndarray:
        full = f"{key}.{field}"
        value = data.get(field)
        ok = (
            isinstance(value, (list, tuple))
            and len(value) == 3
            and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value
            )
        )
        if not ok:
            if field in data:
                self.fail(full, f"expected [x, y, z] (three numbers), got {value!r}")
            return np.full(3, math.nan)
        return np.array(value, dtype=float)


def parse_geometry(data: Any, loc: Locations, name: str) -> HandGeometry:
    """Validate parsed YAML and build a HandGeometry; every problem is reported at once."""
    r = _Reader(loc)
    top = r.mapping(data, "", _TOP_KEYS, _TOP_KEYS)
    palm_radius = r.number(top, "", "palm_radius", positive=True) if "palm_radius" in top else math.nan
    phalanx_mass = r.number(top, "", "phalanx_mass", positive=True) if "phalanx_mass" in top else math.nan

    base = np.zeros((5, 3))
    base_rotation = np.tile(np.eye(3), (5, 1, 1))
    length = np.zeros((5, 3))
    radius = np.zeros((5, 3))
    particle_at = np.full((5, 3), 0.5)
    valid = np.zeros((5, 3), dtype=bool)
    fingers = r.mapping(top.get("fingers", {}), "fingers", FINGERS, FINGERS) if "fingers" in top else {}
    for f, finger in enumerate(FINGERS):
        if finger not in fingers:
            continue
        key = f"fingers.{finger}"
        phalanges = finger_phalanges(finger)
        allowed = ("base", "base_rotation", *phalanges)
        spec = r.mapping(fingers[finger], key, allowed, allowed)
        if "base" in spec:
            base[f] = r.vec3(spec, key, "base")
        if "base_rotation" in spec:
            rot = r.vec3(spec, key, "base_rotation")
            if np.all(np.isfinite(rot)):
                base_rotation[f] = euler_to_matrix(rot)
        for k, phalanx in enumerate(phalanges):
            if phalanx not in spec:
                continue
            pkey = f"{key}.{phalanx}"
            p = r.mapping(spec[phalanx], pkey, _PHALANX_KEYS, ("length", "radius"))
            valid[f, k] = True
            length[f, k] = r.number(p, pkey, "length", positive=True)
            radius[f, k] = r.number(p, pkey, "radius", positive=True)
            if "particle_at" in p:
                at = r.number(p, pkey, "particle_at")
                if not 0.0 <= at <= 1.0:
                    r.fail(f"{pkey}.particle_at", f"must be within [0, 1], got {at}")
                particle_at[f, k] = at

    n = len(FINGER_JOINTS)
    joint_min, joint_max, joint_rest = np.zeros(n), np.zeros(n), np.zeros(n)
    joints = (
        r.mapping(top.get("joints", {}), "joints", FINGER_JOINTS, FINGER_JOINTS) if "joints" in top else {}
    )
    for j, joint in enumerate(FINGER_JOINTS):
        if joint not in joints:
            continue
        key = f"joints.{joint}"
        spec = r.mapping(joints[joint], key, _JOINT_KEYS, _JOINT_KEYS)
        lo, hi, rest = (r.number(spec, key, k) for k in _JOINT_KEYS)
        if lo > hi:
            r.fail(f"{key}.min", f"min {lo} is above max {hi}")
        elif not lo <= rest <= hi:
            r.fail(f"{key}.rest", f"rest {rest} is outside [min, max] = [{lo}, {hi}]")
        joint_min[j], joint_max[j], joint_rest[j] = lo, hi, rest

    if r.errors:
        raise r.errors[0] if len(r.errors) == 1 else MultipleConfigError(r.errors)
    return HandGeometry(
        name=name,
        source=loc.file,
        palm_radius=palm_radius,
        phalanx_mass=phalanx_mass,
        base=base,
        base_rotation=base_rotation,
        length=length,
        radius=radius,
        particle_at=particle_at,
        valid=valid,
        joint_min=joint_min,
        joint_max=joint_max,
        joint_rest=joint_rest,
    )


_CACHE: dict[tuple[Path, int], HandGeometry] = {}


def load_geometry(name: str | Path = "human_right") -> HandGeometry:
    """Read a geometry file: a path, or the name of a shipped file under ``config/geometry/``.

    Parsed files are cached by path and modification time.
    """
    path = resolve_config(name, "geometry")
    try:
        key = (Path(path).resolve(), Path(path).stat().st_mtime_ns)
    except OSError:
        key = None
    if key is None or key not in _CACHE:
        data, loc = load_yaml(path)  # a missing file raises ConfigError here
        geom = parse_geometry(data, loc, Path(path).stem)
        if key is None:
            return geom
        _CACHE[key] = geom
    return _CACHE[key]
