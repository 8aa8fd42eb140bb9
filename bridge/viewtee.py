"""Where a view's frames come from: tees on the outputs a run already has.

- ``DriveLogTee``: a drive log with ``DriveLogWriter``'s interface (``write``, ``close``, ``rows``,
  ``path``, ``created``) that writes every ``CycleRecord`` to the CSV log first, then offers it to a
  ``ViewSink`` as a ``CycleFrame`` — with the simulated spheres of that cycle when the source is a
  live simulation (the dry-run, and drive). The drive loop is not changed: it writes its log.
- ``ChunkTee``: the ``on_chunk`` hook of ``sim.run.simulate`` that feeds the trajectory log (if any)
  and offers a copy of each chunk's rows (the chunk buffer is reused) as ``SimRows``.

Whatever goes wrong on the view's side stops the view (``ViewSink.fail``), never the run: the log
row is written before the view is offered anything, and an error of the log itself still propagates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from sim.names import PHASES

from .drivelog import CycleRecord
from .viewsink import ViewSink


@dataclass(frozen=True)
class SimRows:
    """Rows of one simulated scenario: ``t`` (S,) s, ``phase`` (S,) names (or empty: not shown),
    ``q`` (S, 25) joint angles, ``pos`` (S, 16, 3) m and ``contact`` (S, 16) bool in
    ``names.PARTICLES`` order, ``radius`` (16,) m."""

    t: np.ndarray
    phase: tuple[str, ...]
    q: np.ndarray
    pos: np.ndarray
    contact: np.ndarray
    radius: np.ndarray


@dataclass(frozen=True)
class CycleFrame:
    """One drive cycle as logged (``record``), its number, and the simulation's spheres then (one row
    of ``SimRows``, or None for a source without a simulation: a replay)."""

    record: CycleRecord
    cycle: int
    spheres: SimRows | None = None


def sim_rows(rows: Any, radius: np.ndarray, b: int = 0) -> SimRows:
    """A copy of scenario ``b`` of a ``sim.run.Trajectory`` (a chunk, or a whole run)."""
    return SimRows(
        t=np.array(rows.t[:, b], dtype=float),
        phase=tuple(PHASES[int(k)] for k in rows.phase[:, b]),
        q=np.array(rows.q[:, b], dtype=float),
        pos=np.array(rows.pos[:, b], dtype=float),
        contact=np.array(rows.contact[:, b], dtype=bool),
        radius=np.array(radius, dtype=float),
    )


def state_rows(state: Any, radius: np.ndarray, b: int = 0) -> SimRows:
    """One row: a copy of scenario ``b`` of a ``sim.state.State`` (the initial state of a run)."""
    return SimRows(
        t=np.array([float(state.t[b])]),
        phase=(PHASES[int(state.phase[b])],),
        q=np.array(state.q[b : b + 1], dtype=float),
        pos=np.array(state.pos[b : b + 1], dtype=float),
        contact=np.array(state.collided[b : b + 1], dtype=bool),
        radius=np.array(radius, dtype=float),
    )


def source_spheres(source: Any) -> Callable[[], SimRows] | None:
    """For a source that runs a simulation (``SimulationSource``: it has ``state`` and ``model``), a
    function giving a one-row copy of its current spheres; None for any other source."""
    if not (hasattr(source, "state") and hasattr(source, "model")):
        return None
    radius = np.array(source.model.radius[0], dtype=float)

    def now() -> SimRows:
        return state_rows(source.state, radius)  # copied: the state's arrays are reused

    return now


class DriveLogTee:
    """A drive log that also offers every record to ``sink`` (see the module's docstring)."""

    def __init__(self, log: Any, sink: ViewSink, spheres: Callable[[], SimRows] | None = None):
        self.log = log
        self.sink = sink
        self.spheres = spheres
        self._cycle = 0
        self._to_log = True  # the log's own ``keep`` decision for the record that comes next

    @property
    def path(self) -> Path:
        return self.log.path

    @property
    def created(self) -> bool:
        return self.log.created

    @property
    def rows(self) -> int:
        return self.log.rows

    def keep(self, phase: str, event: str) -> bool:
        """The view takes every cycle; the log keeps what its ``keep`` says (``--log-every``)."""
        keep = getattr(self.log, "keep", None)
        self._to_log = True if keep is None else keep(phase, event)
        return True

    def write(self, rec: CycleRecord) -> None:
        to_log, self._to_log = self._to_log, True  # (the stop row comes without a keep)
        if to_log:
            self.log.write(rec)  # first, and its errors are the run's
        try:
            frame = CycleFrame(rec, self._cycle, self.spheres() if self.spheres is not None else None)
            self._cycle += 1
            self.sink.offer(frame)
        except Exception as err:
            self.sink.fail(err)

    def close(self, **meta: Any) -> None:
        """Close the log (its errors propagate), then the view (which never raises)."""
        try:
            self.log.close(**meta)
        finally:
            self.sink.close()

    def __enter__(self) -> DriveLogTee:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ChunkTee:
    """``on_chunk`` for ``sim.run.simulate``: ``log`` (a ``TrajectoryLog``, or None), then the view."""

    def __init__(self, log: Any, sink: ViewSink, b: int = 0):
        self.log = log
        self.sink = sink
        self.b = b

    def __call__(self, model: Any, rows: Any) -> None:
        if self.log is not None:
            self.log(model, rows)
        try:
            self.sink.offer(sim_rows(rows, model.radius[self.b], self.b))
        except Exception as err:
            self.sink.fail(err)

    def initial(self, model: Any, state: Any) -> None:
        """The run's initial state (the chunks start with the state after the first step), offered
        after them: its phase is left out, the first chunk has already shown it."""
        try:
            self.sink.offer(replace(state_rows(state, model.radius[self.b], self.b), phase=()))
        except Exception as err:
            self.sink.fail(err)

    def close(self, **meta: Any) -> None:
        try:
            if self.log is not None:
                self.log.close(**meta)
        finally:
            self.sink.close()
