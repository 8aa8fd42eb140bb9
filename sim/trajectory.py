"""The simulation's trajectory log: one CSV row per step, and a ``.meta.json`` sidecar.

Columns: ``t``, ``phase``, the 25 joint names (rad; palm_t* in m), ``<particle>.x/.y/.z`` (m) for the
15 hand particles and the object, then ``<particle>.contact`` (0/1) for the same 16. The sidecar holds
the scenario, every particle's radius and mass, dt, gravity, units and the graspbridge version.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .infra.csvlog import CsvLogWriter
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
        "particles": {
            name: {"radius": float(model.radius[b, i]), "mass": float(model.mass[b, i])}
            for i, name in enumerate(PARTICLES)
        },
    }


def trajectory_row(state: Any, b: int = 0) -> list[Any]:
    """One log row for scenario ``b`` of ``state``."""
    return [
        float(state.t[b]) if np.ndim(state.t) else float(state.t),
        PHASES[int(state.phase[b])],
        *state.q[b].tolist(),
        *state.pos[b].reshape(-1).tolist(),
        *state.collided[b].astype(int).tolist(),
    ]


class TrajectoryLog:
    """``on_step`` hook for ``sim.run.simulate`` that writes scenario ``b`` of each step.

    The file and its sidecar are created on the first step (the sidecar needs the built model).
    """

    def __init__(self, path: str | Path, scenario: Scenario, b: int = 0):
        self.path = Path(path)
        self.scenario = scenario
        self.b = b
        self.writer: CsvLogWriter | None = None

    def __call__(self, model: Any, state: Any) -> None:
        if self.writer is None:
            self.writer = CsvLogWriter(self.path, COLUMNS, trajectory_meta(self.scenario, model, self.b))
        self.writer.write(trajectory_row(state, self.b))

    def close(self, **meta: Any) -> None:
        if self.writer is not None:
            self.writer.close(**meta)

    def __enter__(self) -> TrajectoryLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
