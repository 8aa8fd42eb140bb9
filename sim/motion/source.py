"""A scenario's recording as the simulation's motion: the pose to follow at every step.

:func:`load_motion` reads ``scenario.motion.file`` with the reader its format names (by suffix when
``format: auto``, the way log writers are chosen), puts it on the scenario's step and into the world:

- a **joint CSV** (``sim.motion.jointcsv``): joints the file does not have hold their open pose (the
  palm its start pose); short gaps are interpolated (``motion.max_gap``); no filter (a log of this
  project is smooth already);
- **landmarks** (``sim.motion.landmark_files``) and **BVH** (``sim.motion.bvh``): retargeted onto the
  scenario's hand geometry, resampled and low-passed (``sim.motion.captured``; ``motion.cutoff_hz``).
  ``motion.frame: camera`` turns MediaPipe's camera-aligned frame (y down, z away from the camera)
  into the world's (y up) first: ``(x, y, z) -> (x, −y, −z)``, a half turn about x.

``motion.origin`` is then added to the palm's positions. Finger joints are clamped to the geometry's
limits. The recording's first frame is the hand's pose at t = 0; a recording shorter than the scenario
holds its last pose, and one longer is cut (a warning says so).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry import HandGeometry
from ..infra.errors import ConfigError
from ..infra.paths import config_dir
from ..kinematics import FINGER_Q0
from ..names import JOINTS
from .captured import PALM_EULER, joints_from_landmarks
from .landmark_files import LandmarkTrack
from .resample import resample

LANDMARK_SUFFIXES = (".json", ".jsonl")
CAMERA_TO_WORLD = np.diag([1.0, -1.0, -1.0])  # MediaPipe's world-landmark axes -> the simulation's


@dataclass(frozen=True)
class Motion:
    """The pose to follow: ``q`` ``(steps + 1, 25)``, row k at t = k·dt (``names.JOINTS`` order; row 0
    is the pose at t = 0). ``warnings``: what the run can go on with but a user should know."""

    source: str
    q: np.ndarray
    warnings: tuple[str, ...]


def motion_path(scenario) -> Path:
    """Where ``motion.file`` is: as given (relative to the scenario file that names it, else to the
    working directory), else a shipped recording under ``config/motion/``."""
    name = Path(scenario.motion.file)
    where = scenario.where("motion.file")
    candidates = [name]
    if not name.is_absolute() and ":" in where:  # named in a scenario file (file:line)
        candidates.insert(0, Path(where.rsplit(":", 1)[0]).parent / name)
    candidates.append(config_dir() / "motion" / name.name)
    for path in candidates:
        if path.is_file():
            return path
    raise ConfigError(
        f"no recording {scenario.motion.file!r} (neither a file nor a name under config/motion/)",
        key="motion.file",
        where=where,
    )


def motion_format(path: Path, declared: str) -> str:
    """``joints``, ``landmarks`` or ``bvh``: as declared, or from the suffix (a ``.csv`` is landmarks
    when its header has ``x0``, else joints; a ``.csv.gz`` is a gzipped joint log)."""
    if declared != "auto":
        return declared
    if path.name.lower().endswith(".csv.gz"):
        return "joints"
    suffix = path.suffix.lower()
    if suffix in LANDMARK_SUFFIXES:
        return "landmarks"
    if suffix == ".bvh":
        return "bvh"
    if suffix == ".csv":
        with open(path, encoding="utf-8-sig", errors="replace") as f:
            header = f.readline().strip().split(",")
        return "landmarks" if "x0" in header else "joints"
    raise ConfigError(
        f"cannot tell the format of {path.name!r} from its suffix; "
        "set motion.format to joints, landmarks or bvh",
        key="motion.format",
    )


def load_motion(scenario, geometry: HandGeometry) -> Motion:
    """The recording of ``scenario.motion`` on its step, in the world, for ``geometry``'s hand."""
    spec = scenario.motion
    path = motion_path(scenario)
    kind = motion_format(path, spec.format)
    dt = scenario.dt
    warnings: list[str] = []
    if kind == "joints":
        q, gaps = _joints(path, scenario, geometry, warnings)
    else:
        track = _track(path, kind, spec.bvh_map)
        warnings += list(track.warnings)
        if spec.frame == "camera":
            track = _turned(track, CAMERA_TO_WORLD)
        on_step = joints_from_landmarks(track, geometry, dt, cutoff_hz=spec.cutoff_hz, max_gap_s=spec.max_gap)
        q, gaps = on_step.values, on_step.gaps
    for column, t0, t1 in gaps:
        if column == 0:  # every column of a lost frame has the gap: report it once
            warnings.append(f"{path}: no data from t = {t0:.3f} s to {t1:.3f} s: the last pose is held")
    q = q.copy()
    q[:, 0:3] += np.asarray(spec.origin)
    q[:, FINGER_Q0:] = np.clip(q[:, FINGER_Q0:], geometry.joint_min, geometry.joint_max)
    rows = scenario.steps + 1
    if q.shape[0] > rows:
        warnings.append(
            f"{path}: the recording lasts {(q.shape[0] - 1) * dt:.2f} s; the scenario runs "
            f"{scenario.duration:g} s (duration), so its end is not played"
        )
        q = q[:rows]
    elif q.shape[0] < rows:
        q = np.vstack([q, np.repeat(q[-1:], rows - q.shape[0], axis=0)])
    return Motion(str(path), np.ascontiguousarray(q), tuple(warnings))


def _joints(path: Path, scenario, geometry: HandGeometry, warnings: list[str]):
    from .jointcsv import read_joint_csv

    targets = read_joint_csv(path)
    warnings += targets.warnings
    on_step = resample(
        targets.t, targets.q, scenario.dt, max_gap_s=scenario.motion.max_gap, unwrap=PALM_EULER
    )
    q = on_step.values
    hold = np.concatenate([scenario.hand.start_position, scenario.hand.start_rotation, geometry.joint_rest])
    for j in range(len(JOINTS)):
        if np.isnan(q[:, j]).all():
            q[:, j] = hold[j]  # not in the file: the open pose (the palm: the scenario's start pose)
    return q, on_step.gaps


def _track(path: Path, kind: str, bone_map: str | None) -> LandmarkTrack:
    if kind == "landmarks":
        from .landmark_files import read_landmarks

        return read_landmarks(path)
    from .bvh import read_bvh

    return read_bvh(path, bone_map)


def _turned(track: LandmarkTrack, rot: np.ndarray) -> LandmarkTrack:
    from dataclasses import replace

    return replace(track, landmarks=track.landmarks @ rot.T)
