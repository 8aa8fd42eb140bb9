"""The drive log: what was commanded, what reached the bus, and what came back, one row per cycle.

Columns, in order:
- ``t`` (s since the trajectory started), ``phase`` (simulation phase, or ``ramp``/``replay``),
- ``q.<joint>`` (rad, m for palm_t*) for the 25 joints: the commanded joint angles,
- per servo ID, in hand-file order: ``goal.<id>`` (ticks written), ``pos.<id>`` (ticks read back),
  ``load.<id>`` (the model's load/current units), ``ok.<id>`` (1 = fresh read this cycle, 0 = failed;
  then pos/load are empty, never a stale value),
- ``cycle_ms`` (time of this cycle's bus transaction), ``late_ms`` (how far the cycle started after its
  slot), ``event`` (empty, or what happened: a limit clamp, a fault, the stop reason).

The sidecar ``.meta.json`` holds the hand file's text and sha256, the scenario, the buses and the
version. Rows are flushed as written (``sim.infra.csvlog``), so a killed run leaves a readable log.

``read_targets`` reads the joint targets back for ``replay`` — from a drive log (``q.<joint>``) or a
simulation trajectory (bare joint names) — and rejects, before anything is sent, a log with missing
or duplicated columns, NaN targets, time going backwards or jumping by more than ``MAX_ROW_GAP_S``,
or joints the hand does not know. ``stop`` rows (the last row of an interrupted or fault-stopped
drive, whose targets are empty) are skipped; a UTF-8 byte-order mark is accepted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sim import __version__
from sim.infra.csvlog import CsvLogWriter, read_csv_log
from sim.infra.errors import ConfigError
from sim.names import JOINTS

from .errors import LogFormatError

FORMAT = "graspbridge-drive-log"
MAX_ROW_GAP_S = 10.0  # a trajectory's rows are a cycle or a step apart; a longer jump is not a trajectory


def columns(servo_ids: Sequence[int]) -> list[str]:
    cols = ["t", "phase", *(f"q.{j}" for j in JOINTS)]
    for sid in servo_ids:
        cols += [f"goal.{sid}", f"pos.{sid}", f"load.{sid}", f"ok.{sid}"]
    cols += ["cycle_ms", "late_ms", "event"]
    return cols


@dataclass
class CycleRecord:
    """One cycle, as the drive loop saw it."""

    t: float
    phase: str
    q: Sequence[float]  # (25,) commanded joint angles
    goals: dict[int, int]
    positions: dict[int, int | None]  # None = read failed this cycle
    loads: dict[int, int | None]
    cycle_ms: float = 0.0
    late_ms: float = 0.0
    event: str = ""


class DriveLogWriter:
    """Writes ``CycleRecord`` rows for a fixed list of servo IDs. Context manager; idempotent close."""

    def __init__(self, path: str | Path, servo_ids: Sequence[int], meta: dict[str, Any], **options: Any):
        """``options`` go to ``CsvLogWriter`` (``force``, ``inputs``, ``lazy``, ``unique``): the path is
        checked here, before anything moves."""
        self.servo_ids = list(servo_ids)
        meta = {"format": FORMAT, "version": __version__, **meta}
        self._w = CsvLogWriter(path, columns(self.servo_ids), meta, what="drive log", **options)

    @property
    def path(self) -> Path:
        """Where the log is (a unique default name may have moved on to ``-2`` ...)."""
        return self._w.path

    @property
    def created(self) -> bool:
        return self._w.created

    def write(self, rec: CycleRecord) -> None:
        row: list[Any] = [rec.t, rec.phase, *(float(v) for v in rec.q)]
        for sid in self.servo_ids:
            pos = rec.positions.get(sid)
            load = rec.loads.get(sid)
            row += [rec.goals.get(sid), pos, load if pos is not None else None, int(pos is not None)]
        row += [round(rec.cycle_ms, 4), round(rec.late_ms, 4), rec.event]
        self._w.write(row)

    @property
    def rows(self) -> int:
        return self._w.rows

    def close(self, **meta: Any) -> None:
        self._w.close(**meta)

    def __enter__(self) -> DriveLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class Targets:
    """Joint targets read from a log: t (T,) seconds from 0, q (T, 25) rad with NaN for joints absent."""

    path: Path
    t: np.ndarray
    q: np.ndarray
    phases: list[str]
    joints_present: list[str]
    warnings: list[str] = field(default_factory=list)


def read_targets(
    path: str | Path, known_joints: Sequence[str] = JOINTS, needed_joints: Sequence[str] = ()
) -> Targets:
    """Joint targets from a drive log or a simulation trajectory; every problem is a LogFormatError.

    ``needed_joints`` (the joints the hand's servos are driven by) must all be present and finite.
    """
    try:
        log = read_csv_log(path, required=["t"])
    except ConfigError as err:
        raise LogFormatError(str(err)) from err
    if any(c.startswith("q.") for c in log.columns):  # a drive log
        names = {c[2:]: c for c in log.columns if c.startswith("q.")}
    else:  # a simulation trajectory: joints are bare names; particle columns have dots
        names = {c: c for c in log.columns if "." not in c and c not in ("t", "phase")}
    unknown = [j for j in names if j not in known_joints]
    if unknown:
        raise LogFormatError(f"joints the hand does not know: {', '.join(unknown)}", where=f"{path}:1")
    missing = [j for j in needed_joints if j not in names]
    if missing:
        raise LogFormatError(f"missing columns for joints: {', '.join(missing)}", where=f"{path}:1")
    phase_at = log.columns.index("phase") if "phase" in log.columns else None
    if phase_at is not None:  # the stop row of an interrupted drive carries no targets
        kept = [(n, r) for n, r in enumerate(log.rows, start=2) if r[phase_at] != "stop"]
        log.rows = [r for _, r in kept]
        lines = [n for n, _ in kept]
    else:
        lines = list(range(2, len(log.rows) + 2))
    if not log.rows:
        raise LogFormatError("the log has no rows with targets", where=str(path))
    try:
        t = np.array(log.floats("t"))
        q = np.full((len(log.rows), len(JOINTS)), math.nan)
        for j, col in names.items():
            q[:, JOINTS.index(j)] = log.floats(col)
    except ConfigError as err:
        raise LogFormatError(str(err)) from err
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        raise LogFormatError("t is not a finite number", key="t", where=f"{path}:{lines[bad_t[0]]}")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = back[0] + 1
        raise LogFormatError(
            f"time goes backwards ({t[i - 1]} -> {t[i]})", key="t", where=f"{path}:{lines[i]}"
        )
    jump = np.flatnonzero(np.diff(t) > MAX_ROW_GAP_S)
    if jump.size:
        i = jump[0] + 1
        raise LogFormatError(
            f"time jumps by {t[i] - t[i - 1]:.6g} s ({t[i - 1]} -> {t[i]}); a replay accepts at most "
            f"{MAX_ROW_GAP_S:g} s between rows",
            key="t",
            where=f"{path}:{lines[i]}",
        )
    for j in needed_joints:
        col = q[:, JOINTS.index(j)]
        bad = np.flatnonzero(~np.isfinite(col))
        if bad.size:
            raise LogFormatError(
                f"not a finite number: {col[bad[0]]}", key=names[j], where=f"{path}:{lines[bad[0]]}"
            )
    phases = log.column("phase") if "phase" in log.columns else [""] * len(log.rows)
    return Targets(Path(path), t - t[0], q, phases, list(names), log.warnings)
