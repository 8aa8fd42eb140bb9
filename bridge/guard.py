"""Torque goes off on every exit path: normal end, an error, a signal, interpreter exit.

``TorqueGuard(buses)`` is a context manager. Inside it, every signal in ``STOP_SIGNALS`` raises
``StopRequested`` in the main thread, so the run unwinds through its ``finally`` blocks (the log gets
its ``stop`` row, torque goes off) instead of dying mid-cycle, and the command exits 128 + N; an
``atexit`` hook covers paths that skip ``__exit__``. Turning torque off never raises: failures are
collected and reported.

``STOP_SIGNALS`` is the one list of the signals that stop a run, derived from the platform's signals:
every signal whose default action ends the process (SIGHUP from a closed terminal or a dropped SSH
session, SIGINT, SIGQUIT, SIGTERM, SIGUSR1/2, SIGPIPE, SIGALRM, SIGVTALRM, SIGPROF, SIGXCPU, SIGIO,
SIGPWR, SIGSTKFLT, the real-time signals ...), except

- SIGKILL and SIGSTOP, which cannot be caught (after a SIGKILL, ``graspbridge torque-off``);
- the signals a fault in the process itself raises (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGTRAP, SIGSYS,
  SIGABRT): the faulting code cannot return to Python to unwind;
- SIGXFSZ, which Python ignores so that a write past the file-size limit fails with an error instead:
  a log write that fails stops the run the safe way (torque off, one line), like a full disk;
- the signals whose default is to do nothing or to pause (SIGCHLD, SIGCONT, SIGURG, SIGWINCH,
  SIGTSTP, SIGTTIN, SIGTTOU).

A signal that is ignored when the guard starts (``nohup`` ignores SIGHUP; a shell ignores SIGINT
for a background job) or that the embedding program handles itself is left as it is -- except
SIGPIPE, which Python itself ignores at start-up.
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


def _not_stopping() -> set[int]:
    """The signals that never stop a run (module docstring), those of them this platform has."""
    names = (
        "SIGKILL SIGSTOP "  # cannot be caught
        "SIGSEGV SIGBUS SIGFPE SIGILL SIGTRAP SIGSYS SIGABRT SIGEMT "  # raised by a fault in the process
        "SIGXFSZ "  # ignored by Python: the write past the limit fails instead
        "SIGCHLD SIGCLD SIGCONT SIGURG SIGWINCH SIGTSTP SIGTTIN SIGTTOU SIGINFO"  # default: ignore/pause
    )
    return {int(getattr(signal, n)) for n in names.split() if hasattr(signal, n)}


def stop_signals() -> tuple[int, ...]:
    """The platform's signals that stop a run, ascending: every valid signal but ``_not_stopping()``.
    Computed once at import as ``STOP_SIGNALS``; a function so that tests (and mutation testing, which
    cannot switch mutants in import-time code) can check the derivation itself."""
    skip = _not_stopping()
    return tuple(sorted(int(s) for s in signal.valid_signals() if int(s) not in skip))


STOP_SIGNALS: tuple[int, ...] = stop_signals()
_PYTHON_IGNORES = {int(getattr(signal, "SIGPIPE", -1))}  # Python sets SIG_IGN itself at start-up


def signal_name(signum: int) -> str:
    """``SIGHUP``; a real-time signal without a name of its own is ``SIGRTMIN+3``."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        rtmin = getattr(signal, "SIGRTMIN", None)
        return f"SIGRTMIN+{signum - rtmin}" if rtmin is not None and signum > rtmin else f"signal {signum}"


class StopRequested(KeyboardInterrupt):
    """A signal in ``STOP_SIGNALS`` arrived; ``signum`` says which (exit code 128 + signum)."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal_name(signum))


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

    SIGNALS = STOP_SIGNALS

    def __init__(self, buses: Sequence[_TorqueOff], on_release: Callable[[list[Any]], None] | None = None):
        self.buses = list(buses)
        self.on_release = on_release
        self.failures: list[Any] = []
        self._released = False
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        raise StopRequested(signum)

    @staticmethod
    def _takes_over(sig: int, current: Any) -> bool:
        """Whether the guard handles ``sig``: its disposition ends the process (the default, Python's
        Ctrl-C handler, or another guard), or it is SIGPIPE, which Python ignores itself."""
        if current in (signal.SIG_DFL, signal.default_int_handler, None):
            return True
        if current == signal.SIG_IGN:
            return sig in _PYTHON_IGNORES
        return isinstance(getattr(current, "__self__", None), TorqueGuard)

    def __enter__(self) -> TorqueGuard:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                try:
                    current = signal.getsignal(sig)
                    if self._takes_over(sig, current):
                        self._previous[sig] = signal.signal(sig, self._handler)
                except (OSError, ValueError):  # a signal this platform reserves
                    continue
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
            for sig in self._previous:
                signal.signal(sig, signal.SIG_IGN)
        try:
            self.release()
        finally:
            atexit.unregister(self.release)
            for sig, previous in self._previous.items():
                signal.signal(sig, previous)
