"""The simulation's trajectory log: one CSV row per step, and a ``.meta.json`` sidecar.

Columns: ``t``, ``phase``, the 25 joint names (rad; palm_t* in m), ``<particle>.x/.y/.z`` (m) for the
15 hand particles and the object, then ``<particle>.contact`` (0/1) for the same 16. The sidecar holds
the scenario, every particle's radius and mass, dt, gravity, units and the graspbridge version.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from . import __version__
from .infra.csvlog import CsvLogWriter, sidecar_path
from .infra.paths import check_output
from .names import JOINTS, PARTICLES, PHASES
from .scenario import Scenario

COLUMNS: tuple[str, ...] = (
    "t",
    "phase",
    *JOINTS,
    *(f"{p}.{axis}" for p in PARTICLES for axis in "xyz"),
    *(f"{p}.contact" for p in PARTICLES),
)

UNITS: Mapping[str, str] = {
    "t": "s",
    "palm_tx/ty/tz": "m",
    "palm_rx/ry/rz and finger joints": "rad",
    "<particle>.x/y/z": "m",
    "<particle>.contact": "0/1",
    "mass": "kg",
    "radius": "m",
}


def trajectory_meta(scenario: Scenario, model: Any, b: int = 0) -> dict[str, Any]:
    """The sidecar for scenario ``b`` of a batch built from ``scenario``."""
    return {
        "format": "graspbridge-sim-trajectory",
        "version": __version__,
        "scenario": scenario.flat(),
        "dt": scenario.dt,
        "gravity": scenario.gravity,
        "units": dict(UNITS),
        **model.grasps[b].as_dict(),
        "particles": {
            name: {"radius": float(model.radius[b, i]), "mass": float(model.mass[b, i])}
            for i, name in enumerate(PARTICLES)
        },
    }


def trajectory_rows(rows: Any, b: int = 0) -> Iterator[list[Any]]:
    """The log rows of scenario ``b`` in ``rows`` (a ``sim.run.Trajectory`` of some steps)."""
    q, pos = rows.q[:, b].tolist(), rows.pos[:, b].reshape(len(rows.t), -1).tolist()
    contact = rows.contact[:, b].astype(int).tolist()
    for k, t in enumerate(rows.t[:, b].tolist()):
        yield [t, PHASES[int(rows.phase[k, b])], *q[k], *pos[k], *contact[k]]


class TrajectoryLog:
    """``on_chunk`` hook for ``sim.run.simulate`` that writes scenario ``b`` of every step.

    The path is checked here, before anything runs (``sim.infra.paths.check_output``: never an input of
    the run, ``inputs``, nor without ``force`` an existing file); the file and its sidecar are created
    with the first rows (the sidecar needs the built model).
    """

    # The writer of the rows (a subclass may write another format): made with the first rows as
    # ``writer_class(path, COLUMNS, meta, force=, inputs=, what=)``, with ``write(row)`` and ``close``.
    writer_class: Any = CsvLogWriter

    def __init__(self, path: str | Path, scenario: Scenario, b: int = 0, *, force: bool = False, inputs=()):
        self.path = Path(path)
        self.scenario = scenario
        self.b = b
        self.force, self.inputs = force, list(inputs)
        check_output(self.path, what="trajectory log", force=force, inputs=self.inputs,
                     companions=self.companions())  # fmt: skip
        self.writer: Any = None

    def companions(self) -> list[Path]:
        """Files written beside the log (checked with it): the CSV's sidecar."""
        return [sidecar_path(self.path)]

    def __call__(self, model: Any, rows: Any) -> None:
        if self.writer is None:
            meta = trajectory_meta(self.scenario, model, self.b)
            self.writer = self.writer_class(
                self.path, COLUMNS, meta, force=self.force, inputs=self.inputs, what="trajectory log"
            )
        for row in trajectory_rows(rows, self.b):
            self.writer.write(row)

    def close(self, **meta: Any) -> None:
        if self.writer is not None:
            self.writer.close(**meta)

    def __enter__(self) -> TrajectoryLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
