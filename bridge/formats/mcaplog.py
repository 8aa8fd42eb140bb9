"""Logs as MCAP with ROS 2 messages: the same rows as the CSV logs, for Foxglove and ROS 2 tools.

A ``--log`` ending in ``.mcap`` writes this instead of a CSV (``bridge.commands._shared``). Every row
becomes messages stamped with its time (``header.stamp`` and ``log_time``: the wall clock when the
file was created plus the row's ``t``):

- ``/joint_states`` (``sensor_msgs/msg/JointState``): the commanded joints, named as ``names.JOINTS``
  (a row without a finite target, the stop row of a drive, has none);
- ``/measured_joint_states`` (drive logs): the joints as the servos' read positions put them, through
  the hand's joint map (NaN where a read failed; the hand's mapped joints only);
- ``/spheres`` (trajectories, ``visualization_msgs/msg/MarkerArray``): the 15 hand spheres and the
  object, ``ns`` the particle's name, sized by its radius, red while in contact;
- ``/graspbridge/row`` (``diagnostic_msgs/msg/DiagnosticArray``): every other column, key and value
  exactly as the CSV writes them (``t``, ``phase``, the contacts, a drive's goal/pos/load/ok per
  servo, ``q_meas`` per joint, ``limits``, ``cycle_ms``, ``late_ms``, ``event``).

The sidecar's content is the metadata record ``graspbridge`` (each key's value as JSON), written
when the file is created, with ``graspbridge.clock`` (``t0_ns``: the wall clock the stamps start
from); ``graspbridge.close`` holds what closing adds (``rows``, ``stopped_by`` ...).
Each row is flushed as one chunk, so a killed run leaves the rows before it readable (the reader in
``jointstates`` takes them with a warning). The rules of the CSV logs hold: the path is checked when
the writer is made, before anything runs or moves; the file is created by the first row; never over
an input of the run; an existing file only with ``force``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from sim.infra.csvlog import cell_text
from sim.infra.errors import OutputError
from sim.infra.paths import check_output, open_output
from sim.names import JOINTS, OBJECT, PARTICLES
from sim.trajectory import TrajectoryLog

from . import ros2msgs as msgs
from .optional import require

SUFFIX = ".mcap"
FRAME = "world"  # the simulation's world frame: y up, metres
JOINT_TOPIC, MEASURED_TOPIC = "/joint_states", "/measured_joint_states"
SPHERE_TOPIC, ROW_TOPIC = "/spheres", "/graspbridge/row"
META, META_CLOSE = "graspbridge", "graspbridge.close"
_SKIN, _CONTACT, _OBJECT = (0.85, 0.7, 0.6, 1.0), (0.9, 0.15, 0.15, 1.0), (0.2, 0.4, 0.9, 1.0)


def is_mcap(path: str | Path) -> bool:
    return Path(path).suffix.lower() == SUFFIX


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


class _Layout:
    """Which columns go to which message."""

    def __init__(self, columns: Sequence[str], meta: Mapping[str, Any]):
        self.t = columns.index("t")
        self.phase = columns.index("phase") if "phase" in columns else None
        self.joints = [
            (i, c.removeprefix("q.")) for i, c in enumerate(columns) if c.removeprefix("q.") in JOINTS
        ]
        self.spheres = [
            (
                p,
                [columns.index(f"{p}.{a}") for a in "xyz"],
                columns.index(f"{p}.contact") if f"{p}.contact" in columns else None,
            )
            for p in PARTICLES
            if f"{p}.x" in columns
        ]
        taken = {i for i, _ in self.joints} | {i for _, xyz, _ in self.spheres for i in xyz}
        self.rest = [(i, c) for i, c in enumerate(columns) if i not in taken]
        particles = meta.get("particles", {})
        self.radius = {p: float(particles.get(p, {}).get("radius", 0.01)) for p, _, _ in self.spheres}


class McapLogWriter:
    """Rows of ``columns`` as ROS 2 messages in an MCAP file (see the module). The interface of
    ``sim.infra.csvlog.CsvLogWriter``: ``write(row)``, ``rows``, ``created``, an idempotent
    ``close(**meta)``, a context manager. ``write`` takes ``measured``: joint name -> value (a drive's
    read-back joints) for ``/measured_joint_states``."""

    def __init__(
        self,
        path: str | Path,
        columns: Sequence[str],
        meta: Mapping[str, Any],
        *,
        force: bool = False,
        inputs: Iterable[str | Path] = (),
        what: str = "log",
    ):
        self.path = Path(path)
        self.columns = list(columns)
        self.meta: dict[str, Any] = dict(meta)
        self.meta.setdefault("columns", self.columns)
        self.what, self.force = what, force
        self.rows = 0
        self.failed: OutputError | None = None
        self._file: Any = None
        self._ros: Any = None
        self._closed = False
        self._made = False
        check_output(self.path, what=what, force=force, inputs=inputs)
        self._writer_module = require("mcap_ros2.writer", f"an MCAP {what}")
        self._layout = _Layout(self.columns, self.meta)
        self._t0 = 0

    @property
    def created(self) -> bool:
        """Whether the file exists yet (it is created by the first row)."""
        return self._made

    def _create(self) -> None:
        try:
            file = open_output(self.path, force=self.force, what=self.what, binary=True)
        except FileExistsError:
            raise OutputError(
                f"the {self.what} already exists: pass --force to overwrite it, or choose another path",
                where=str(self.path),
            ) from None
        try:
            ros = self._writer_module.Writer(file)
            self._schemas = {
                n: ros.register_msgdef(n, msgs.definition(n))
                for n in (msgs.JOINT_STATE, msgs.MARKER_ARRAY, msgs.DIAGNOSTIC_ARRAY)
            }
            ros.add_metadata(META, {k: json.dumps(v) for k, v in self.meta.items()})
            self._t0 = time.time_ns()
            ros.add_metadata(f"{META}.clock", {"t0_ns": str(self._t0)})
            self._flush(ros)
        except OSError as err:
            file.close()
            raise self._failure(err) from None
        self._file, self._ros = file, ros  # set last: a failed creation leaves nothing to close
        self._made = True

    @staticmethod
    def _flush(ros: Any) -> None:
        # the ROS 2 writer has no flush of its own; its mcap Writer's public flush() ends the chunk
        ros._writer.flush()

    def _failure(self, err: OSError) -> OutputError:
        kept = f"the {self.rows} rows written before it are kept" if self.rows else "no row was written"
        self.failed = OutputError(
            f"cannot write the {self.what}: {err.strerror or err} ({kept})", where=str(self.path)
        )
        return self.failed

    def write(self, row: Sequence[Any], measured: Mapping[str, float] | None = None) -> None:
        if self.failed is not None:
            raise self.failed
        if self._closed:
            raise ValueError(f"log {self.path} is closed")
        if len(row) != len(self.columns):
            raise ValueError(f"row has {len(row)} values, header has {len(self.columns)}")
        if self._ros is None:
            self._create()
        lay = self._layout
        ns = self._t0 + round(float(row[lay.t]) * 1e9)
        header = {"stamp": _stamp(ns), "frame_id": FRAME}
        out: list[tuple[str, str, dict]] = []
        q = [float(row[i]) for i, _ in lay.joints]
        if lay.joints and any(math.isfinite(v) for v in q):
            out.append(
                (
                    JOINT_TOPIC,
                    msgs.JOINT_STATE,
                    {"header": header, "name": [j for _, j in lay.joints], "position": q},
                )
            )
        if measured is not None:
            out.append(
                (
                    MEASURED_TOPIC,
                    msgs.JOINT_STATE,
                    {
                        "header": header,
                        "name": list(measured),
                        "position": [float(v) for v in measured.values()],
                    },
                )
            )
        if lay.spheres:
            out.append(
                (
                    SPHERE_TOPIC,
                    msgs.MARKER_ARRAY,
                    {"markers": [self._marker(header, k, s, row) for k, s in enumerate(lay.spheres)]},
                )
            )
        values = [{"key": c, "value": cell_text(row[i])} for i, c in lay.rest]
        phase = cell_text(row[lay.phase]) if lay.phase is not None else ""
        status = {"level": 0, "name": "graspbridge", "message": phase, "values": values}
        out.append((ROW_TOPIC, msgs.DIAGNOSTIC_ARRAY, {"header": header, "status": [status]}))
        try:
            for topic, schema, message in out:
                self._ros.write_message(
                    topic, self._schemas[schema], message, log_time=ns, publish_time=ns, sequence=self.rows
                )
            self._flush(self._ros)
        except OSError as err:
            raise self._failure(err) from None
        self.rows += 1

    def _marker(self, header: dict, k: int, sphere, row: Sequence[Any]) -> dict:
        name, xyz, contact = sphere
        d = 2.0 * self._layout.radius[name]
        colour = _OBJECT if name == OBJECT else _SKIN
        if contact is not None and str(row[contact]) in ("1", "True"):
            colour = _CONTACT
        return {
            "header": header,
            "ns": name,
            "id": k,
            "type": msgs.SPHERE,
            "action": msgs.ADD,
            "pose": {
                "position": dict(zip("xyz", (float(row[i]) for i in xyz), strict=True)),
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            },
            "scale": {"x": d, "y": d, "z": d},
            "color": dict(zip("rgba", colour, strict=True)),
            "lifetime": {"sec": 0, "nanosec": 0},
            "frame_locked": False,
        }

    def close(self, **meta_on_close: Any) -> None:
        """Write the closing metadata and the file's summary, and close it (``OutputError`` if that
        fails, unless a write already failed)."""
        if self._closed:
            return
        self._closed = True
        ros, file = self._ros, self._file
        self._ros = self._file = None
        if ros is None:
            return  # never created
        try:
            if self.failed is None:
                ros.add_metadata(
                    META_CLOSE, {k: json.dumps(v) for k, v in {**meta_on_close, "rows": self.rows}.items()}
                )
                ros.finish()
            file.close()
        except OSError as err:
            if self.failed is None:
                raise self._failure(err) from None

    def __enter__(self) -> McapLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class McapTrajectoryLog(TrajectoryLog):
    """``sim.trajectory.TrajectoryLog`` writing MCAP: the path is checked here, before anything runs;
    the file is created with the first rows (its metadata needs the built model)."""

    writer_class = McapLogWriter

    def __init__(self, path: str | Path, scenario: Any, b: int = 0, *, force: bool = False, inputs=()):
        super().__init__(path, scenario, b, force=force, inputs=inputs)
        require("mcap_ros2.writer", "an MCAP trajectory log")

    def companions(self) -> list[Path]:
        return []  # the meta is inside the file


def mcap_drive_log(
    path: str | Path, hand: Any, meta: dict[str, Any], *, force: bool = False, inputs=(), every: int = 1
):
    """A ``bridge.drivelog.DriveLogWriter`` that writes MCAP, with the measured joints (the read
    positions through the hand's joint map) on ``/measured_joint_states``."""
    from bridge.drivelog import DriveLogWriter
    from sim.names import JOINT_INDEX

    joints = hand.mapped_joints

    def measured(rec) -> dict[str, float] | None:
        if not rec.positions or rec.q_meas is None:
            return None  # the stop row: nothing was read
        return {j: float(rec.q_meas[JOINT_INDEX[j]]) for j in joints}

    def make(columns: Sequence[str], full_meta: dict[str, Any]) -> McapLogWriter:
        return McapLogWriter(path, columns, full_meta, force=force, inputs=inputs, what="drive log")

    return DriveLogWriter(
        path, hand.ids, meta, measured_joints=joints, make_writer=make, measured=measured, every=every
    )
