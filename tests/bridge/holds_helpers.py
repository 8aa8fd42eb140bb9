"""Helpers for the tests of the contact holds: readings by servo ID, as a test writes them, turned
into the ``PresentRead`` the drive loop hands ``ContactHolds.update_arrays``."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from bridge.buses.base import Reading
from bridge.buses.present import PresentRead


def present(
    ids: tuple[int, ...], positions: Mapping[int, Reading], loads: Mapping[int, Reading]
) -> PresentRead:
    """A read in the order of ``ids``: a servo left out, or whose reading failed or has no value, is
    not fresh. Integer values are int64, as a bus reads them; a test that writes a float load gets
    float64 (an event prints it as written: ``load 149.0``)."""

    def arrays(readings: Mapping[int, Reading]) -> tuple[np.ndarray, np.ndarray]:
        got = [readings.get(sid) for sid in ids]
        fresh = [r is not None and r.ok and r.value is not None for r in got]
        values = [r.value if f else 0 for r, f in zip(got, fresh, strict=True)]
        exact = np.int64 if all(type(v) is int for v in values) else float
        return np.array(values, dtype=exact), np.array(fresh, dtype=bool)

    p, ok = arrays(positions)
    v, load_ok = arrays(loads)
    n = len(ids)
    return PresentRead(ids, p, v, ok, load_ok, np.full(n, np.nan), np.zeros(n, dtype=np.int64), {}, {})


def update(holds, positions: Mapping[int, Reading], loads: Mapping[int, Reading], q: np.ndarray) -> list[str]:
    """``holds.update_arrays`` of readings by servo ID."""
    return holds.update_arrays(present(holds.jointmap.ids, positions, loads), q)
