"""A log read back as the scene of every row: where each sphere was, how big, which touched.

Two kinds of log are read (told apart by their columns):

- a **simulation trajectory** (``graspbridge simulate --log``, ``sim.trajectory``): positions and
  contacts are columns; the radii come from its ``.meta.json`` sidecar;
- a **drive log** (``dry-run``/``drive``/``replay --log``, ``bridge.drivelog``): only the commanded
  joints ``q.<joint>``. The hand's spheres are placed from them by the simulation's forward
  kinematics, with the geometry of the scenario kept in the sidecar. A drive log has no object: it is
  drawn where the scenario puts it at the start, and ``Run.notes`` says so (a run driven by a live
  stream, or whose fingers stopped on a servo's load, cannot be simulated again to find it). It has
  no contacts either. A replay's log keeps no scenario: the shipped default scenario's geometry is
  used, and said in the notes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from sim.infra.csvlog import CsvLog, read_csv_log, sidecar_path
from sim.infra.errors import ConfigError
from sim.names import JOINTS, OBJECT_INDEX, PARTICLES, PHASES

SIMULATION, DRIVE = "simulation", "drive"
OBJECT_NOT_LOGGED = "object at its start position (a drive log does not record it)"
DEFAULT_GEOMETRY = "no scenario in the log's sidecar (a replay): the default scenario's hand and object"


@dataclass(frozen=True)
class Run:
    """Every row of a log as a scene. ``N`` rows, 16 particles (``sim.names.PARTICLES``).

    ``t`` (N,) s; ``phase`` (N,) names; ``q`` (N, 25) joints; ``pos`` (N, 16, 3) m; ``radius`` (16,)
    m; ``contact`` (N, 16) bool; ``log`` the CSV as read (other columns, the sidecar)."""

    kind: Literal["simulation", "drive"]
    path: Path
    t: np.ndarray
    phase: tuple[str, ...]
    q: np.ndarray
    pos: np.ndarray
    radius: np.ndarray
    contact: np.ndarray
    log: CsvLog
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = field(default=())

    @property
    def rows(self) -> int:
        return len(self.t)


def log_kind(log: CsvLog) -> str:
    if "palm.x" in log.columns:
        return SIMULATION
    if "q.palm_tx" in log.columns:
        return DRIVE
    raise ConfigError(
        "neither a simulation trajectory (no palm.x column) nor a drive log (no q.palm_tx column)",
        where=f"{log.path}:1",
    )


def read_run(path: str | Path, *, place_hand: bool = True) -> Run:
    """Read a simulation trajectory or a drive log (ConfigError naming file:line/field if unusable).

    Without ``place_hand`` a drive log's spheres are not placed (``pos`` and ``radius`` are NaN): what
    a plot over time needs, and it needs no scenario."""
    log = read_csv_log(path, required=("t", "phase"))
    kind = log_kind(log)
    if not log.rows:
        raise ConfigError("the log has no rows", where=str(log.path))
    t = _column(log, "t")
    phase = tuple(log.column("phase"))
    if kind == SIMULATION:
        return _simulation_run(log, t, phase)
    return _drive_run(log, t, phase, place_hand)


def _column(log: CsvLog, name: str) -> np.ndarray:
    return np.array(log.floats(name), dtype=float)


def _columns(log: CsvLog, names: Sequence[str]) -> np.ndarray:
    missing = [n for n in names if n not in log.columns]
    if missing:
        more = f" and {len(missing) - 1} more" if len(missing) > 1 else ""
        raise ConfigError(f"missing column {missing[0]}{more}", where=f"{log.path}:1")
    return np.stack([_column(log, n) for n in names], axis=1)


def _simulation_run(log: CsvLog, t: np.ndarray, phase: tuple[str, ...]) -> Run:
    q = _columns(log, JOINTS)
    pos = _columns(log, [f"{p}.{a}" for p in PARTICLES for a in "xyz"]).reshape(-1, len(PARTICLES), 3)
    contact = _columns(log, [f"{p}.contact" for p in PARTICLES]) > 0.5
    side = sidecar_path(log.path)
    particles = log.meta.get("particles")
    if not isinstance(particles, dict):
        raise ConfigError(
            "no particle radii: the trajectory's sidecar is missing or has none", where=str(side)
        )
    radius = []
    for name in PARTICLES:
        r = particles.get(name, {}).get("radius") if isinstance(particles.get(name), dict) else None
        if not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
            raise ConfigError(f"expected a radius > 0 (m), got {r!r}", key=f"particles.{name}.radius",
                              where=str(side))  # fmt: skip
        radius.append(float(r))
    return Run(SIMULATION, log.path, t, phase, q, pos, np.array(radius), contact, log,
               warnings=tuple(log.warnings))  # fmt: skip


def log_scenario(log: CsvLog) -> tuple[Any, tuple[str, ...]]:
    """The scenario a drive log's sidecar keeps (``meta["scenario"]``, the flat dict), without its
    recording (only the geometry is needed to place the hand), and the notes to show with it: a
    sidecar without one (a replay's) gives the shipped default scenario, and says so."""
    from sim.scenario import build_scenario, load_scenario

    side = str(sidecar_path(log.path))
    flat = log.meta.get("scenario")
    if flat is None and log.meta:
        return load_scenario(), (DEFAULT_GEOMETRY,)
    if not isinstance(flat, dict):
        raise ConfigError("no scenario in the drive log's sidecar (needed to place the hand)", where=side)
    flat = {**flat, "motion.file": None}
    return build_scenario([(flat, lambda key: f"{side}: scenario")]), ()


def _drive_run(log: CsvLog, t: np.ndarray, phase: tuple[str, ...], place_hand: bool) -> Run:
    from sim.kinematics import forward_kinematics_q
    from sim.model import build_model

    q = _columns(log, [f"q.{j}" for j in JOINTS])
    contact = np.zeros((len(t), len(PARTICLES)), dtype=bool)
    if not place_hand:
        nan = np.full((len(t), len(PARTICLES), 3), np.nan)
        return Run(DRIVE, log.path, t, phase, q, nan, np.full(len(PARTICLES), np.nan), contact, log,
                   warnings=tuple(log.warnings))  # fmt: skip
    scenario, notes = log_scenario(log)
    model = build_model([scenario] * len(t))
    pos = np.empty((len(t), len(PARTICLES), 3))
    pos[:, :OBJECT_INDEX] = forward_kinematics_q(model, np.nan_to_num(q))
    pos[~np.isfinite(q).all(axis=1), :OBJECT_INDEX] = np.nan  # a row without a target: nothing drawn
    pos[:, OBJECT_INDEX] = scenario.object.position
    return Run(DRIVE, log.path, t, phase, q, pos, np.array(model.radius[0], dtype=float), contact, log,
               notes=(*notes, OBJECT_NOT_LOGGED), warnings=tuple(log.warnings))  # fmt: skip


def pick_row(run: Run, at: str | None) -> int:
    """The row a still shows: ``None`` -> the moment the grasp closes (the first row in phase
    ``lift``; else the last row); a phase name -> its first row; a number -> the first row at or
    after that time (s). ConfigError (``--at``) for a phase the log never reaches or a time outside."""
    if at is None:
        return run.phase.index("lift") if "lift" in run.phase else run.rows - 1
    if at in run.phase:
        return run.phase.index(at)
    try:
        when = float(at)
    except ValueError:
        known = list(dict.fromkeys(run.phase))
        kind = "a phase of this log" if at not in PHASES else "a phase this log reaches"
        raise ConfigError(
            f"expected a time (s) or {kind} ({', '.join(known)}), got {at!r}", where="--at"
        ) from None
    t0, t1 = float(np.nanmin(run.t)), float(np.nanmax(run.t))
    if not (math.isfinite(when) and t0 - 1e-9 <= when <= t1 + 1e-9):
        raise ConfigError(f"the log runs from t = {t0:g} to {t1:g} s, got {at}", where="--at")
    return int(np.flatnonzero(run.t >= when - 1e-9)[0])
