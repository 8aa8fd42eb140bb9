"""Captured frames onto the simulation's step: any frame rate in, one value per step out.

:func:`resample` interpolates each column linearly at ``t = 0, dt, 2 dt, ...`` up to the last frame.
A gap between two usable samples (frames missing, or a value missing: NaN) is interpolated when it is
at most ``max_gap_s`` long; a longer one holds the last sample until the next, and is reported, so a
hand that was lost by the tracker for a second does not glide through the object in a straight line.
Angles are interpolated as given (the Euler angles of a palm are unwrapped first, so a turn through
±π is not a full turn back).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_MAX_GAP_S = 0.1  # s: six frames at 60 Hz


@dataclass(frozen=True)
class Resampled:
    """``values`` ``(S, C)`` at ``t`` ``(S,)``; ``gaps``: ``(column, from_s, to_s)`` of each gap
    longer than the bound (held, not interpolated)."""

    t: np.ndarray
    values: np.ndarray
    gaps: tuple[tuple[int, float, float], ...]


def resample(
    t: np.ndarray,
    values: np.ndarray,
    dt: float,
    *,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    unwrap: tuple[int, ...] = (),
) -> Resampled:
    """Frames at times ``t`` ``(F,)`` (s, not decreasing; a repeated time keeps its last frame) with
    ``values`` ``(F, C)`` -> one row per step of ``dt`` from ``t[0]`` (shifted to 0) to the last frame.
    ``unwrap``: columns that are angles to unwrap before interpolating. A column with no usable
    sample stays NaN. Raises ValueError for shapes that do not match, a decreasing time or dt <= 0."""
    t = np.asarray(t, dtype=float)
    v = np.array(values, dtype=float)
    if v.ndim != 2 or t.ndim != 1 or t.shape[0] != v.shape[0] or t.shape[0] == 0:
        raise ValueError(f"times {t.shape} and values {v.shape} must be (F,) and (F, C) with F >= 1")
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    if np.any(np.diff(t) < 0.0) or not np.all(np.isfinite(t)):
        raise ValueError("frame times must be finite and must not decrease")
    keep = np.append(np.diff(t) > 0.0, True)  # of frames with the same time, the last
    t, v = t[keep] - t[0], v[keep]
    steps = int(np.floor(t[-1] / dt + 1e-9)) + 1
    grid = np.arange(steps) * dt
    out = np.full((steps, v.shape[1]), np.nan)
    gaps: list[tuple[int, float, float]] = []
    for c in range(v.shape[1]):
        ok = np.isfinite(v[:, c])
        if not ok.any():
            continue
        tc, vc = t[ok], v[ok, c]
        if c in unwrap:
            vc = np.unwrap(vc)
        out[:, c] = np.interp(grid, tc, vc)
        for i in np.flatnonzero(np.diff(tc) > max_gap_s + 1e-12):
            inside = (grid > tc[i]) & (grid < tc[i + 1])
            out[inside, c] = vc[i]  # held: a lost hand does not glide
            gaps.append((c, float(tc[i]), float(tc[i + 1])))
    return Resampled(grid, out, tuple(gaps))
