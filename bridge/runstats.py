"""Running statistics of a long run: bounded memory whatever the number of samples.

A drive of an hour at 100 Hz has 360,000 cycles; a summary needs their median, a high percentile
and the maximum, not the cycles. ``RunningStats`` keeps the count, the sum, the minimum and the
maximum exactly, and the quantiles from a streaming histogram with logarithmic bins:

    bin(x) = floor(log(x / FLOOR) / log(1 + REL))     for x >= FLOOR; one bin for 0 <= x < FLOOR

A quantile is the geometric centre of the bin that holds its rank, clamped to [min, max], so it is
within ``REL / 2`` (0.5 %) of a sample of that rank (exact for a run whose samples are all equal;
``FLOOR`` and below read as 0). The histogram holds at most one entry per occupied bin: from
``FLOOR`` = 1 ns to a day in milliseconds that is under 3,300 entries, however long the run.
"""

from __future__ import annotations

import math

__all__ = ["RunningStats"]

REL = 0.01  # relative width of a bin
FLOOR = 1e-6  # below this (in the samples' unit) a sample counts as 0
_LOG_STEP = math.log1p(REL)
_ZERO_BIN = -1


class RunningStats:
    """``add(x)`` samples (non-negative floats: times, sizes); ``count``, ``mean``, ``min``, ``max``
    exactly, ``median`` and ``quantile(p)`` within 0.5 % (see the module docstring)."""

    __slots__ = ("_bins", "count", "max", "min", "total")

    def __init__(self) -> None:
        self.count = 0
        self.total = 0.0
        self.min = math.inf
        self.max = -math.inf
        self._bins: dict[int, int] = {}

    def add(self, x: float) -> None:
        if not x >= 0:  # NaN or negative: not a duration; kept out of every figure
            return
        self.count += 1
        self.total += x
        if x < self.min:
            self.min = x
        if x > self.max:
            self.max = x
        b = _ZERO_BIN if x < FLOOR else int(math.log(x / FLOOR) / _LOG_STEP)
        bins = self._bins
        bins[b] = bins.get(b, 0) + 1

    def __len__(self) -> int:
        return self.count

    def __bool__(self) -> bool:
        return self.count > 0

    @property
    def mean(self) -> float:
        return self.total / self.count if self.count else 0.0

    @property
    def median(self) -> float:
        return self.quantile(0.5)

    def quantile(self, p: float) -> float:
        """The ``p`` quantile (0 <= p <= 1) of the samples so far; 0.0 when there are none."""
        if not 0.0 <= p <= 1.0:
            raise ValueError(f"quantile must be in [0, 1], got {p!r}")
        if not self.count:
            return 0.0
        rank = p * (self.count - 1)  # 0-based rank, as numpy's default (linear) interpolation uses
        seen = 0
        for b in sorted(self._bins):
            seen += self._bins[b]
            if seen > rank:
                value = 0.0 if b == _ZERO_BIN else FLOOR * math.exp((b + 0.5) * _LOG_STEP)
                return min(max(value, self.min), self.max)
        return self.max  # pragma: no cover  (the counts sum to count)

    def summary(self, digits: int = 4) -> dict[str, float | int]:
        """``{count, mean, median, p99, max}`` rounded, for a run's summary."""
        if not self.count:
            return {"count": 0}
        return {
            "count": self.count,
            "mean": round(self.mean, digits),
            "median": round(self.median, digits),
            "p99": round(self.quantile(0.99), digits),
            "max": round(self.max, digits),
        }
