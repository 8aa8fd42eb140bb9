"""The live view of a calibration step: each servo's present position and the least and greatest
reading so far, while the user moves the fingers.

``live_text`` is the pure part (servo -> one line); ``LiveView`` redraws those lines from the
session's background sampler a few times a second. On a terminal the lines are updated in place
(ANSI cursor-up and erase-line); elsewhere (a pipe, a log file) a plain block is written only when a
value changed, at most every ``plain_every_s`` seconds, so a log stays readable.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import TextIO

from .calibration import record_range
from .handfile import ServoSpec


def live_text(servo: ServoSpec, samples: Sequence[int]) -> str:
    """``servo 3 (index_mcp: index_proximal_x): now 2071, min 1893, max 2460 (567 ticks)`` -- or
    ``no reading yet``. Min and max follow the travel across the encoder's seam (``record_range``)."""
    who = servo.describe()
    if not samples:
        return f"{who}: no reading yet"
    rec = record_range(samples, servo.model)
    seam = " (crossed the seam)" if rec.crossed_seam else ""
    return f"{who}: now {samples[-1]}, min {rec.lo}, max {rec.hi} ({rec.span} ticks){seam}"


class LiveView:
    """Shows ``live_text`` for the servos of one step at a time (``start`` ... ``stop``).

    ``stream``: where to write; ``tty``: update in place (default: ``stream.isatty()``);
    ``interval_s``: redraw period; ``plain_every_s``: least time between two plain blocks.
    """

    def __init__(
        self,
        stream: TextIO,
        *,
        tty: bool | None = None,
        interval_s: float = 0.1,
        plain_every_s: float = 2.0,
        clock: Callable[[], float] | None = None,
    ):
        import time

        self.stream = stream
        self.tty = stream.isatty() if tty is None else tty
        self.interval_s = interval_s
        self.plain_every_s = plain_every_s
        self.clock = clock or time.monotonic
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._drawn = 0  # lines on screen from the last in-place draw
        self._last: list[str] | None = None
        self._last_plain = -1e9

    def start(
        self, servos: Sequence[ServoSpec], samples: Callable[[int, int], list[int]], marks: dict
    ) -> None:
        """Show ``servos``; ``samples(id, since)`` gives a servo's readings from index ``since``
        (``PositionSampler.samples``), ``marks`` each servo's index at the start of the step."""
        self.stop()
        self._stop.clear()
        self._drawn, self._last = 0, None

        def lines() -> list[str]:
            return ["  " + live_text(s, samples(s.id, marks.get(s.id, 0))) for s in servos]

        def run() -> None:
            while not self._stop.is_set():
                self.draw(lines())
                self._stop.wait(self.interval_s)
            if not self.tty:  # on a terminal the Enter that ended the step moved the cursor: leave it
                self.draw(lines(), final=True)

        self._thread = threading.Thread(target=run, name="calibration live view", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop redrawing (the last state stays on screen)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._thread = None

    def draw(self, lines: list[str], *, final: bool = False) -> None:
        """Write ``lines``: in place on a terminal; as a plain block elsewhere when they changed (at
        most every ``plain_every_s``, and always the final state)."""
        if lines == self._last:
            return
        out = self.stream
        if self.tty:
            up = f"\x1b[{self._drawn}F" if self._drawn else ""  # back to the first line drawn
            out.write(up + "".join(f"\x1b[2K{line}\n" for line in lines))
            self._drawn = len(lines)
        else:
            now = self.clock()
            if not final and now - self._last_plain < self.plain_every_s:
                return
            out.write("".join(f"{line}\n" for line in lines))
            self._last_plain = now
        out.flush()
        self._last = lines
