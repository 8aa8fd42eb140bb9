"""Progress on long runs: one self-overwriting line on a terminal, nothing when output is redirected.

The line gives the cycle (of how many), the phase, the time since the start, the rate so far, the
process's resident memory (``rss_mb``) and the time left -- so an hour-long run shows whether it
keeps up and whether its memory stays flat.
"""

from __future__ import annotations

import os
import sys
import time
from typing import TextIO


def rss_mb() -> float | None:
    """This process's resident memory now (MB), from ``/proc/self/statm`` (Linux); elsewhere its
    peak so far (``resource.getrusage``), or None when neither is available."""
    try:
        with open("/proc/self/statm", "rb") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        return peak_rss_mb()


def peak_rss_mb() -> float | None:
    """The most resident memory this process has had (MB), or None where it cannot be read."""
    try:
        import resource
    except ImportError:  # not on this platform
        return None
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1e6 if sys.platform == "darwin" else peak / 1e3  # bytes on macOS, KiB elsewhere


class Progress:
    """``update(cycle, total, phase)`` at most a few times a second; ``done()`` ends the line.

    Writes to stderr, and only if stderr is a terminal (so logs, pipes and CI stay clean).
    """

    def __init__(
        self,
        label: str,
        stream: TextIO | None = None,
        *,
        interval_s: float = 0.25,
        enabled: bool | None = None,
        unit: str = "cycle",
    ):
        self.label = label
        self.unit = unit
        self._start = time.monotonic()
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.interval_s = interval_s
        self._last = 0.0
        self._shown = False

    def update(self, cycle: int, total: int | None, phase: str = "", seconds_per_cycle: float = 0.0) -> None:
        """``total`` None: a run of unknown length (a live stream): the line shows the time so far."""
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < self.interval_s and (total is None or cycle < total):
            return
        self._last = now
        where = f"  phase {phase:<8}" if phase else ""
        elapsed = now - self._start
        rss = rss_mb()
        how = f"  {cycle / elapsed if elapsed > 0 else 0.0:6.0f} per s" + (
            f"  RSS {rss:6.1f} MB" if rss is not None else ""
        )
        if total is None:
            text = f"\r{self.label}: {self.unit} {cycle}{where}  {elapsed:6.1f} s so far{how}"
            self._show(text)
            self._shown = self.enabled
            return
        if seconds_per_cycle <= 0 and cycle > 0:  # estimate from the rate so far
            seconds_per_cycle = elapsed / cycle
        left = max(0, total - cycle) * seconds_per_cycle
        text = (
            f"\r{self.label}: {self.unit} {cycle}/{total}{where}  {elapsed:6.1f} s{how}  {left:5.1f} s left"
        )
        self._show(text)
        self._shown = self.enabled

    def done(self) -> None:
        if self._shown:
            self._show("\n")
            self._shown = False

    def _show(self, text: str) -> None:
        """A terminal that has gone away (closed window, dropped SSH: EIO) turns progress off; it never
        stops the run from reaching its own end or its stop signal (SIGHUP)."""
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):
            self.enabled = False
