"""Torque goes off on every exit path: normal end, an error, Ctrl-C, SIGTERM, interpreter exit.

``TorqueGuard(buses)`` is a context manager. Inside it, SIGINT and SIGTERM raise ``StopRequested`` in
the main thread, so the drive loop unwinds through its ``finally`` blocks (the log gets its last row,
torque goes off) instead of dying mid-cycle; an ``atexit`` hook covers paths that skip ``__exit__``.
Turning torque off never raises: failures are collected and reported.
"""

from __future__ import annotations

import atexit
import signal
import threading
from collections.abc import Callable, Sequence
from types import FrameType
from typing import Any, Protocol


class _TorqueOff(Protocol):
    def torque_off_all(self) -> list[Any]: ...


class StopRequested(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived; ``signum`` says which (exit code 128 + signum)."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


def stop_behind(err: BaseException) -> StopRequested | None:
    """The StopRequested that ``err`` wraps, if any: a signal handler that raises inside Python code
    called back from C (a compiled extension's callback) surfaces as a SystemError whose cause is the
    StopRequested. Returns None when no signal is behind it."""
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, StopRequested):
            return err
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return None


class TorqueGuard:
    """Turn torque off on ``buses`` however the block is left. Safe to nest; ``release()`` is idempotent."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, buses: Sequence[_TorqueOff], on_release: Callable[[list[Any]], None] | None = None):
        self.buses = list(buses)
        self.on_release = on_release
        self.failures: list[Any] = []
        self._released = False
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        raise StopRequested(signum)

    def __enter__(self) -> TorqueGuard:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handler)
        atexit.register(self.release)
        return self

    def release(self) -> list[Any]:
        """Torque off on every bus (once); returns what failed."""
        if self._released:
            return self.failures
        self._released = True
        for bus in self.buses:
            try:
                self.failures.extend(bus.torque_off_all() or [])
            except Exception as err:  # never let the exit path raise
                self.failures.append(err)
        if self.on_release is not None:
            self.on_release(self.failures)
        return self.failures

    def __exit__(self, *exc: object) -> None:
        # A second Ctrl-C while torque is going off must not abort the torque-off.
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                signal.signal(sig, signal.SIG_IGN)
        try:
            self.release()
        finally:
            atexit.unregister(self.release)
            for sig, previous in self._previous.items():
                signal.signal(sig, previous)
