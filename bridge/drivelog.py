"""The drive log: what was commanded, what reached the bus, and what came back, one row per cycle.

Columns, in order:
- ``t`` (s since the trajectory started), ``phase`` (simulation phase, or ``ramp``/``replay``),
- ``q.<joint>`` (rad, m for palm_t*) for the 25 joints: the commanded joint angles,
- ``q_meas.<joint>`` for the joints the hand's servos drive: the angles their read positions give
  through the joint map (``JointMap.to_joints``: its least-squares inverse where servos are coupled,
  the solution closest to the command where fewer servos than joints), empty where a servo's read
  failed this cycle -- never an old value; joints no servo drives have no column (the sidecar lists
  them as ``unmeasured_joints``),
- per servo ID, in hand-file order: ``goal.<id>`` (ticks written), ``pos.<id>`` (ticks read back),
  ``load.<id>`` (the model's load/current units), ``ok.<id>`` (1 = fresh read this cycle, 0 = failed;
  then pos/load are empty, never a stale value), ``temp.<id>`` (°C) and ``volt.<id>`` (V): the servo's
  health, on the cycles that read it (every ``health.every``; empty on the others and when the read
  failed),
- ``limits``: how many joint, servo and speed limits clamped this cycle's goals (the summary's
  ``limit_events`` is their sum; the event column names only the joint and servo clamps, as the
  speed clamps are many on every fast move),
- ``cycle_ms`` (time of this cycle's bus transaction), ``late_ms`` (how far the cycle started after its
  slot), ``event`` (empty, or what happened: a limit clamp, a fault, the stop reason).

The sidecar ``.meta.json`` holds the hand file's text and sha256, the scenario, the buses and the
version. Rows are flushed as written (``sim.infra.csvlog``), so a killed run leaves a readable log.

``read_targets`` reads the joint targets back for ``replay`` — from a drive log (``q.<joint>``) or a
simulation trajectory (bare joint names) — with the checks of ``sim.motion.jointcsv`` (the one joint
CSV reader: missing or duplicated columns, NaN targets, time going backwards or jumping by more than
``MAX_ROW_GAP_S``, joints the hand does not know, all refused before anything is sent; ``stop`` rows
skipped), as a LogFormatError.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim import __version__
from sim.infra.csvlog import cell_text
from sim.infra.errors import ConfigError
from sim.motion.jointcsv import MAX_ROW_GAP_S, Targets, read_joint_csv
from sim.names import JOINTS

from .errors import LogFormatError
from .formats.csvlines import LineCsvLogWriter

__all__ = ["MAX_ROW_GAP_S", "CycleRecord", "DriveLogWriter", "Targets", "columns", "read_targets"]

FORMAT = "graspbridge-drive-log"


def columns(servo_ids: Sequence[int], measured_joints: Sequence[str] = ()) -> list[str]:
    cols = ["t", "phase", *(f"q.{j}" for j in JOINTS), *(f"q_meas.{j}" for j in measured_joints)]
    for sid in servo_ids:
        cols += [f"goal.{sid}", f"pos.{sid}", f"load.{sid}", f"ok.{sid}", f"temp.{sid}", f"volt.{sid}"]
    cols += ["limits", "cycle_ms", "late_ms", "event"]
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
    q_meas: Sequence[float] | None = None  # (25,) measured joint angles, NaN = not measured this cycle
    limits: int = 0  # limit clamps of this cycle's goals (speed included)
    temperatures: dict[int, int | None] | None = None  # °C, on the cycles that read health
    volts: dict[int, float | None] | None = None  # V, likewise


class DriveLogWriter:
    """Writes ``CycleRecord`` rows for a fixed list of servo IDs. Context manager; idempotent close."""

    def __init__(
        self,
        path: str | Path,
        servo_ids: Sequence[int],
        meta: dict[str, Any],
        *,
        measured_joints: Sequence[str] = (),
        make_writer: Callable[[list[str], dict[str, Any]], Any] | None = None,
        measured: Callable[[CycleRecord], Mapping[str, float] | None] | None = None,
        every: int = 1,
        **options: Any,
    ):
        """``measured_joints``: the joints with a ``q_meas`` column (the hand's mapped joints).
        ``options`` go to ``CsvLogWriter`` (``force``, ``inputs``, ``lazy``, ``unique``): the path is
        checked here, before anything moves. Another format: ``make_writer(columns, meta)`` makes its
        writer (``bridge.formats.mcaplog``), which also gets ``measured(record)`` with each row.
        ``every``: keep one cycle in ``every`` (see ``keep``)."""
        if not isinstance(every, int) or every < 1:
            raise ValueError(f"every must be a whole number >= 1, got {every!r}")
        self.every = every
        self._cycle = 0
        self._phase: str | None = None
        self.servo_ids = list(servo_ids)
        self.measured_joints = list(measured_joints)
        self._meas_index = [JOINTS.index(j) for j in self.measured_joints]
        self._meas_rows = np.array(self._meas_index, dtype=np.intp)
        meta = {"format": FORMAT, "version": __version__, **meta}
        cols = columns(self.servo_ids, self.measured_joints)
        if make_writer is None:
            self._w = LineCsvLogWriter(path, cols, meta, what="drive log", **options)
        else:
            self._w = make_writer(cols, meta)
        self._measured = measured
        # a writer that takes a formatted row (``bridge.formats.csvlines``) gets ``line``'s text
        self._write_line = getattr(self._w, "write_line", None) if measured is None else None
        self._template: str | None = None  # ``_plain_servo_cells``' format, made on first use
        self._text = io.StringIO()
        self._csv = csv.writer(self._text, lineterminator="\n")  # the quoting of text cells

    @property
    def path(self) -> Path:
        """Where the log is (a unique default name may have moved on to ``-2`` ...)."""
        return self._w.path

    @property
    def created(self) -> bool:
        return self._w.created

    def keep(self, phase: str, event: str) -> bool:
        """Whether this cycle's row is written (``--log-every N``): the drive asks once per cycle,
        in order, before it builds the row. Kept: every ``every``-th cycle (the first included),
        every cycle with an event (a clamp, a contact, a fault: never decimated), and the first
        cycle of each phase. The stop row is always written."""
        k, self._cycle = self._cycle, self._cycle + 1
        changed, self._phase = phase != self._phase, phase
        return bool(event) or changed or k % self.every == 0

    def write(self, rec: CycleRecord) -> None:
        if self._write_line is not None:
            self._write_line(self.line(rec))
        elif self._measured is None:
            self._w.write(self.row(rec))
        else:
            self._w.write(self.row(rec), self._measured(rec))

    def row(self, rec: CycleRecord) -> list[Any]:
        """The log row of one cycle, in ``columns`` order."""
        row: list[Any] = [rec.t, rec.phase, *(float(v) for v in rec.q)]
        if rec.q_meas is None:
            row += [None] * len(self._meas_index)
        else:
            row += [_measured_cell(rec.q_meas[i]) for i in self._meas_index]
        for sid in self.servo_ids:
            pos = rec.positions.get(sid)
            load = rec.loads.get(sid)
            row += [rec.goals.get(sid), pos, load if pos is not None else None, int(pos is not None)]
            temps, volts = rec.temperatures or {}, rec.volts or {}
            volt = volts.get(sid)
            row += [temps.get(sid), None if volt is None else round(volt, 2)]
        row += [rec.limits, round(rec.cycle_ms, 4), round(rec.late_ms, 4), rec.event]
        return row

    def line(self, rec: CycleRecord) -> str:
        """The CSV text of ``row(rec)`` formatted at once: exactly what ``CsvLogWriter.write`` writes
        for that row (``cell_text``: floats by ``repr``, None empty; CSV quoting of the text cells),
        ending in a newline."""
        q = np.asarray(rec.q, dtype=float).tolist()
        parts = [self._quoted(cell_text(rec.t), rec.phase), ",".join(map(repr, q))]
        if self._meas_index:
            if rec.q_meas is None:
                parts.append("," * (len(self._meas_index) - 1))
            else:
                m = np.asarray(rec.q_meas, dtype=float)[self._meas_rows]
                if np.isnan(m).any():  # NaN: not measured (an empty cell)
                    parts.append(",".join(["" if v != v else repr(v) for v in m.tolist()]))
                else:
                    parts.append(",".join(map(repr, m.tolist())))
        goals, positions, loads = rec.goals, rec.positions, rec.loads
        temps, volts = rec.temperatures or {}, rec.volts or {}
        plain = None if temps or volts else self._plain_servo_cells(goals, positions, loads)
        if plain is not None:
            parts.append(plain)
        else:
            cells = []
            for sid in self.servo_ids:
                pos = positions.get(sid)
                if pos is None:
                    cells.append(f"{_cell(goals.get(sid))},,,0")
                else:
                    cells.append(f"{_cell(goals.get(sid))},{_cell(pos)},{_cell(loads.get(sid))},1")
                volt = volts.get(sid)
                cells.append(f"{_cell(temps.get(sid))},{'' if volt is None else cell_text(round(volt, 2))}")
            if cells:
                parts.append(",".join(cells))
        tail = [cell_text(rec.limits), cell_text(round(rec.cycle_ms, 4)), cell_text(round(rec.late_ms, 4))]
        parts.append(",".join(tail))
        parts.append(self._quoted(rec.event))
        return ",".join(parts) + "\n"

    def _plain_servo_cells(self, goals: Mapping, positions: Mapping, loads: Mapping) -> str | None:
        """The servo cells of a row without health cells where every servo has a goal, a fresh
        position and a load, all ints (the usual row): one format; None otherwise."""
        ids = self.servo_ids
        if not ids:
            return None
        try:
            g, p, v = [goals[s] for s in ids], [positions[s] for s in ids], [loads[s] for s in ids]
        except KeyError:
            return None
        flat = g + p + v
        if set(map(type, flat)) != {int}:
            return None
        flat[0::3], flat[1::3], flat[2::3] = g, p, v
        if self._template is None:
            self._template = ",".join(["%d,%d,%d,1,,"] * len(ids))
        return self._template % tuple(flat)

    def _quoted(self, *cells: str) -> str:
        """Text cells joined as the CSV writer joins them (quoted where they hold a comma, a quote or
        a line break; the writer itself does it then)."""
        if not any(c in s for s in cells for c in ',"\n\r'):
            return ",".join(cells)
        self._text.seek(0)
        self._text.truncate()
        self._csv.writerow(cells)
        return self._text.getvalue()[:-1]

    @property
    def rows(self) -> int:
        return self._w.rows

    def close(self, **meta: Any) -> None:
        self._w.close(**meta)

    def __enter__(self) -> DriveLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _cell(v: Any) -> str:
    """``cell_text`` of a value, ints (the usual cell) without its checks."""
    return str(v) if type(v) is int else cell_text(v)


def _measured_cell(v: float) -> float | None:
    return None if v != v else float(v)  # NaN: not measured (an empty cell)


def read_targets(
    path: str | Path, known_joints: Sequence[str] = JOINTS, needed_joints: Sequence[str] = ()
) -> Targets:
    """Joint targets from a drive log or a simulation trajectory (``sim.motion.jointcsv``, whose checks
    it applies) -- CSV, or by its suffix an MCAP file or a ROS 2 bag (``bridge.formats.jointstates``:
    JointState messages, by joint name); every problem is a LogFormatError naming file:line."""
    from .formats.jointstates import is_joint_state_file, read_joint_states

    try:
        if is_joint_state_file(path):
            return read_joint_states(path, known_joints, needed_joints)
        return read_joint_csv(path, known_joints, needed_joints)  # a .csv.gz too (sim.infra.csvlog)
    except ConfigError as err:
        raise LogFormatError(str(err)) from err
