"""TorqueGuard: torque off on normal exit, on an error, and on SIGINT/SIGTERM."""

import os
import signal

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
