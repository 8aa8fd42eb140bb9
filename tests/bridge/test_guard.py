"""TorqueGuard: torque off on normal exit, on an error, and on SIGINT/SIGTERM."""

import os
import signal
import sys

import pytest

from bridge.guard import StopRequested, TorqueGuard


class FakeBus:
    def __init__(self, fail=False):
        self.calls = 0
        self.fail = fail

    def torque_off_all(self):
        self.calls += 1
        if self.fail:
            raise OSError("port vanished")
        return []


def test_normal_exit_turns_torque_off_once():
    bus = FakeBus()
    with TorqueGuard([bus]) as guard:
        pass
    guard.release()
    assert bus.calls == 1


def test_error_exit_turns_torque_off_and_keeps_the_error():
    bus = FakeBus()
    with pytest.raises(ZeroDivisionError), TorqueGuard([bus]):
        1 / 0  # noqa: B018
    assert bus.calls == 1


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_unwinds_and_turns_torque_off(sig):
    bus = FakeBus()
    previous = signal.getsignal(sig)
    with pytest.raises(StopRequested) as err, TorqueGuard([bus]):
        os.kill(os.getpid(), sig)
    assert err.value.signum == sig
    assert bus.calls == 1
    assert signal.getsignal(sig) == previous


def test_a_failing_bus_does_not_stop_the_others():
    bad, good = FakeBus(fail=True), FakeBus()
    with TorqueGuard([bad, good]) as guard:
        pass
    assert good.calls == 1
    assert len(guard.failures) == 1


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGQUIT, signal.SIGUSR2, signal.SIGPIPE])
def test_every_stop_signal_unwinds_and_turns_torque_off(sig):
    bus = FakeBus()
    previous = signal.getsignal(sig)
    with pytest.raises(StopRequested) as err, TorqueGuard([bus]):
        os.kill(os.getpid(), sig)
    assert err.value.signum == sig and str(err.value) == signal.Signals(sig).name
    assert bus.calls == 1
    assert signal.getsignal(sig) == previous


def test_an_ignored_signal_or_a_foreign_handler_is_left_alone():
    def foreign(signum, frame):
        raise LookupError("the embedding program's own handler")

    old_hup = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    old_usr1 = signal.signal(signal.SIGUSR1, foreign)
    try:
        bus = FakeBus()
        with pytest.raises(LookupError), TorqueGuard([bus]):
            os.kill(os.getpid(), signal.SIGHUP)  # ignored (nohup): nothing happens
            os.kill(os.getpid(), signal.SIGUSR1)
        assert bus.calls == 1  # the context manager still turned torque off
        assert (
            signal.getsignal(signal.SIGHUP) == signal.SIG_IGN and signal.getsignal(signal.SIGUSR1) is foreign
        )
    finally:
        signal.signal(signal.SIGHUP, old_hup)
        signal.signal(signal.SIGUSR1, old_usr1)


def test_a_real_time_signal_has_a_name():
    from bridge.guard import signal_name

    assert signal_name(signal.SIGRTMIN + 3) == "SIGRTMIN+3" and signal_name(signal.SIGHUP) == "SIGHUP"


# The derivation of STOP_SIGNALS, checked by calling it: the module computes it at import, where
# mutation testing cannot switch a mutant in (tools/mutate.py bridge/guard.py).
LINUX_NOT_STOPPING = (
    "SIGKILL SIGSTOP SIGSEGV SIGBUS SIGFPE SIGILL SIGTRAP SIGSYS SIGABRT SIGXFSZ "
    "SIGCHLD SIGCONT SIGURG SIGWINCH SIGTSTP SIGTTIN SIGTTOU"
).split()
linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux's signal set")


@linux_only
def test_the_signals_that_never_stop_a_run_are_exactly_the_documented_ones():
    from bridge.guard import _not_stopping

    assert _not_stopping() == {int(getattr(signal, n)) for n in LINUX_NOT_STOPPING}


@linux_only
def test_every_other_signal_stops_a_run_in_ascending_order():
    from bridge.guard import STOP_SIGNALS, stop_signals

    got = stop_signals()
    assert got == STOP_SIGNALS
    assert isinstance(got, tuple) and all(type(s) is int for s in got)
    assert list(got) == sorted(got)
    skip = {int(getattr(signal, n)) for n in LINUX_NOT_STOPPING}
    assert set(got) == {int(s) for s in signal.valid_signals()} - skip
    for name in ("SIGHUP", "SIGINT", "SIGQUIT", "SIGTERM", "SIGUSR1", "SIGPIPE", "SIGALRM", "SIGRTMIN"):
        assert int(getattr(signal, name)) in got


def test_a_signal_the_platform_refuses_does_not_stop_the_guard_taking_the_next_ones():
    class Guard(TorqueGuard):
        SIGNALS = (int(signal.SIGKILL), int(signal.SIGUSR1))  # SIGKILL cannot be caught: OSError

    before = signal.getsignal(signal.SIGUSR1)
    with Guard([FakeBus()]) as guard:
        assert signal.getsignal(signal.SIGUSR1) == guard._handler
        assert int(signal.SIGKILL) not in guard._previous
    assert signal.getsignal(signal.SIGUSR1) == before
