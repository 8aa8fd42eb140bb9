"""Deterministic tests for the safety-path bugs that the suite used to miss (issue 16): each one
fails within seconds when its line of safety code is broken.

- ``Bus.write_register(sid, "goal_position", v)`` goes through the last-line goal check;
- ``TorqueGuard``'s ``atexit`` hook turns torque off at interpreter exit when ``__exit__`` never ran;
- a failed read after a good one never hands back the last good value marked fresh;
- a servo that dies during the start ramp stops the run promptly, inside the ramp.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from bridge.buses.mock import ManualClock, MockBus
from bridge.buses.registry import create_bus
from bridge.drive import DriveConfig, DriveFaultError, Driver, bus_for
from bridge.drivelog import DriveLogWriter, Targets
from bridge.emulator import EmulatedServoSpec, Emulator
from bridge.errors import SafetyError
from bridge.guard import StopRequested, TorqueGuard, stop_behind
from bridge.handfile import load_hand
from bridge.jointmap import JointMap
from bridge.servo_models import get_model
from bridge.sources import ReplaySource
from sim.infra.csvlog import read_csv_log
from sim.names import JOINTS

ROOT = Path(__file__).resolve().parents[2]
DT = 0.01

# The serial backends, each over the emulator's pty with the real SDK: the model per protocol.
SERIAL = {
    "dynamixel2": "xl330-m288",
    "dynamixel1": "ax-12a",
    "feetech-sts": "sts3215",
    "feetech-scs": "scs0009",
}


def _emulator(protocol: str, n: int = 2) -> Emulator:
    specs = [EmulatedServoSpec(i, SERIAL[protocol], initial_position=300 + 10 * i) for i in range(1, n + 1)]
    return Emulator(specs, protocol, clock=ManualClock(1000.0))


# ------------------------------------------------------------------ write_register and the goal check


def _mock(**kw) -> MockBus:
    servos = {1: "xl330-m288", 2: "xl330-m288"}
    return MockBus("mock", 1_000_000, servos, clock=ManualClock(), **kw).open()


@pytest.mark.timeout(10)
@pytest.mark.parametrize("goal", [3001, 999, 4095, 0, -5, 2000.0, 2000.7, True, "2000"])
def test_write_register_refuses_a_goal_outside_the_safe_range_and_sends_nothing(goal):
    # the safe range is narrower than the model's 0..4095, so the firmware alone would take 3500
    bus = _mock(safe_ranges={1: (1000, 3000)})
    before = bus.mock_servos[1].goal
    with pytest.raises(SafetyError) as err:
        bus.write_register(1, "goal_position", goal)
    assert err.value.servo_id == 1
    assert "nothing sent" in str(err.value)
    assert bus.writes == [] and bus.refused == []
    assert bus.mock_servos[1].goal == before
    assert bus.stats.packets_sent == 0


@pytest.mark.timeout(10)
@pytest.mark.parametrize("goal", [1000, 2345, 3000])
def test_write_register_sends_a_goal_inside_the_safe_range(goal):
    bus = _mock(safe_ranges={1: (1000, 3000)})
    bus.write_register(1, "goal_position", goal)
    assert [(w.kind, w.register, w.values) for w in bus.writes] == [("single", "goal_position", {1: goal})]
    assert bus.mock_servos[1].goal == goal


@pytest.mark.timeout(10)
def test_write_register_of_another_item_is_not_taken_for_a_goal():
    # torque_enable=1 is far outside the goal's safe range: only goal_position is checked as a goal
    bus = _mock(safe_ranges={1: (1000, 3000)})
    bus.write_register(1, "torque_enable", 1)
    assert bus.mock_servos[1].torque is True
    assert [(w.register, w.values) for w in bus.writes] == [("torque_enable", {1: 1})]


@pytest.mark.timeout(30)
@pytest.mark.parametrize("protocol", list(SERIAL))
def test_write_register_goal_check_on_the_serial_buses(protocol):
    with _emulator(protocol) as emu:
        lo, hi = 200, 700
        bus = create_bus(
            protocol, emu.port, 1_000_000, dict.fromkeys((1, 2), SERIAL[protocol]), safe_ranges={1: (lo, hi)}
        )
        with bus:
            with pytest.raises(SafetyError):
                bus.write_register(1, "goal_position", hi + 1)
            assert bus.stats.bytes_written == 0
            bus.write_register(1, "goal_position", hi)
            # (an acknowledgement lost on a busy machine makes the bus send the same write again)
            writes = [g.value for g in emu.servo(1).goal_writes]
            assert writes and set(writes) == {hi}


# ------------------------------------------------------------------ the atexit hook of TorqueGuard

_EXIT_SCRIPT = """
import atexit, sys
from bridge.buses.mock import MockBus
from bridge.guard import TorqueGuard

bus = MockBus("mock", 1_000_000, {{1: "xl330-m288", 2: "xl330-m288"}}).open()
bus.set_torque([1, 2], True)

def report():
    # registered before the guard's hook, so it runs after it (atexit runs last in, first out)
    torque = [bus.mock_servos[sid].torque for sid in (1, 2)]
    print("torque at exit:", torque, flush=True)

atexit.register(report)
guard = TorqueGuard([bus])
guard.__enter__()  # entered and never left: __exit__ does not run on this path
print("torque inside:", [bus.mock_servos[sid].torque for sid in (1, 2)], flush=True)
{ending}
"""


@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    "ending",
    ["sys.exit(0)", "raise RuntimeError('boom')", "pass  # the script just ends"],
    ids=["sys.exit", "uncaught-error", "falls-off-the-end"],
)
def test_the_atexit_hook_turns_torque_off_when_exit_is_skipped(ending):
    result = subprocess.run(
        [sys.executable, "-c", _EXIT_SCRIPT.format(ending=ending)],
        capture_output=True,
        text=True,
        timeout=25,
        cwd=ROOT,
    )
    assert "torque inside: [True, True]" in result.stdout, result.stdout + result.stderr
    assert "torque at exit: [False, False]" in result.stdout, result.stdout + result.stderr


@pytest.mark.timeout(10)
def test_leaving_the_guard_unregisters_its_atexit_hook(monkeypatch):
    registered: list = []
    monkeypatch.setattr("bridge.guard.atexit.register", registered.append)
    monkeypatch.setattr("bridge.guard.atexit.unregister", lambda f: registered.remove(f))
    calls = []

    class Bus:
        def torque_off_all(self):
            calls.append(1)
            return []

    with TorqueGuard([Bus()]) as guard:
        assert registered == [guard.release]
    assert registered == [] and calls == [1]


# ------------------------------------------------------------------ TorqueGuard: signals and failures


class _Bus:
    def __init__(self, result=None, error=None, during=None):
        self.result, self.error, self.during, self.calls = result or [], error, during, 0

    def torque_off_all(self):
        self.calls += 1
        if self.during:
            self.during()
        if self.error:
            raise self.error
        return list(self.result)


@pytest.fixture
def default_signals():
    """SIGINT and SIGTERM as a foreground process has them (a shell's background job inherits SIGINT
    ignored, and the guard leaves an ignored signal alone)."""
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


@pytest.mark.timeout(10)
@pytest.mark.usefixtures("default_signals")
def test_a_second_ctrl_c_during_torque_off_does_not_abort_it():
    # the first bus gets a SIGINT while turning torque off: the second must still be turned off
    first = _Bus(during=lambda: os.kill(os.getpid(), signal.SIGINT))
    second = _Bus()
    previous = signal.getsignal(signal.SIGINT)
    try:
        with TorqueGuard([first, second]):
            pass
    except KeyboardInterrupt:
        pytest.fail("a Ctrl-C while torque was going off escaped the guard")
    assert (first.calls, second.calls) == (1, 1)
    assert signal.getsignal(signal.SIGINT) == previous


@pytest.mark.timeout(10)
def test_torque_off_failures_are_collected_and_reported_once():
    seen = []
    buses = [_Bus(result=["servo 3 failed"]), _Bus(error=OSError("gone")), _Bus(result=[])]
    with TorqueGuard(buses, on_release=seen.append) as guard:
        pass
    assert guard.failures[0] == "servo 3 failed" and isinstance(guard.failures[1], OSError)
    assert len(guard.failures) == 2 and seen == [guard.failures]
    assert guard.release() is guard.failures and [b.calls for b in buses] == [1, 1, 1]
    assert len(seen) == 1


@pytest.mark.timeout(10)
def test_a_guard_outside_the_main_thread_leaves_the_signal_handlers_alone():
    bus = _Bus()
    before = {sig: signal.getsignal(sig) for sig in TorqueGuard.SIGNALS}
    errors = []

    def run():
        try:
            with TorqueGuard([bus]):
                assert {sig: signal.getsignal(sig) for sig in TorqueGuard.SIGNALS} == before
        except BaseException as err:  # signal.signal raises ValueError outside the main thread
            errors.append(err)

    t = threading.Thread(target=run)
    t.start()
    t.join(5)
    assert errors == [] and bus.calls == 1


@pytest.mark.timeout(10)
@pytest.mark.usefixtures("default_signals")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_inside_the_guard_a_signal_is_a_stop_request_naming_it(sig):
    with TorqueGuard([_Bus()]):
        handler = signal.getsignal(sig)
        with pytest.raises(StopRequested) as err:
            handler(sig, None)
    assert err.value.signum == sig and str(err.value) == signal.Signals(sig).name
    assert isinstance(err.value, KeyboardInterrupt)


@pytest.mark.timeout(5)
def test_stop_behind_finds_the_signal_behind_a_system_error():
    stop = StopRequested(signal.SIGTERM)
    wrapped = SystemError("error return without exception set")
    wrapped.__cause__ = stop  # `raise SystemError from stop`: no context
    assert stop_behind(wrapped) is stop
    context = SystemError("in a callback")
    context.__context__ = stop
    assert stop_behind(context) is stop
    assert stop_behind(stop) is stop
    assert stop_behind(SystemError("plain")) is None


@pytest.mark.timeout(5)
def test_stop_behind_ends_on_a_cycle_of_causes():
    a, b = SystemError("a"), ValueError("b")
    a.__context__, b.__context__ = b, a  # a cycle, with no signal anywhere in it
    assert stop_behind(a) is None
    a.__cause__ = b
    b.__cause__ = a
    assert stop_behind(b) is None


# ------------------------------------------------------------------ a failed read after a good one


@pytest.mark.timeout(10)
@pytest.mark.parametrize("register", ["present_position", get_model("xl330-m288").load_register])
def test_mock_a_failed_read_after_a_good_one_is_not_fresh(register):
    bus = _mock()
    good = bus.read_register(register, [1, 2])
    assert good[1].ok and good[1].value is not None and good[1].time is not None
    bus.fail_reads(1, None)  # every read of servo 1 fails from now on
    for _ in range(3):
        r = bus.read_register(register, [1, 2])
        assert r[1] == type(r[1])(None, False, None, r[1].error, 3, None)
        assert r[1].error and r[1].attempts == 3
        assert r[2].ok and r[2].value == good[2].value
    assert bus.stats.read_failures[1] == 3 and bus.stats.consecutive_failures[1] == 3
    assert bus.stats.consecutive_failures[2] == 0


@pytest.mark.timeout(10)
def test_mock_read_positions_and_loads_after_a_good_read():
    bus = _mock()
    assert all(r.ok for r in bus.read_positions().values())
    assert all(r.ok for r in bus.read_loads().values())
    bus.silence(2)
    positions, loads = bus.read_positions(), bus.read_loads()
    for readings in (positions, loads):
        assert readings[1].ok
        assert (readings[2].ok, readings[2].value, readings[2].time) == (False, None, None)
    bus.silence(2, False)
    assert bus.read_positions()[2].ok and bus.stats.consecutive_failures[2] == 0


@pytest.mark.timeout(60)
@pytest.mark.parametrize("protocol", list(SERIAL))
def test_serial_a_failed_read_after_a_good_one_is_not_fresh(protocol):
    with _emulator(protocol) as emu:
        bus = create_bus(
            protocol, emu.port, 1_000_000, dict.fromkeys((1, 2), SERIAL[protocol]), retries=1, timeout_s=0.01
        )
        with bus:
            good = bus.read_positions()
            assert {s: r.value for s, r in good.items()} == {1: 310, 2: 320}
            assert all(r.ok for r in good.values())
            emu.kill(1)
            for _ in range(2):
                r = bus.read_positions()
                assert (r[1].ok, r[1].value, r[1].time) == (False, None, None)
                assert r[1].error and r[1].attempts == 2
                assert r[2].ok and r[2].value == 320


# ------------------------------------------------------------------ a servo dying during the start ramp


def _still(n=50):
    q = np.zeros((n, len(JOINTS)))
    return Targets("<test>", np.arange(n) * DT, q, ["close"] * n, list(JOINTS))


@pytest.mark.timeout(20)
def test_a_servo_that_dies_during_the_start_ramp_stops_the_run_inside_the_ramp(tmp_path):
    hand = load_hand("mock25").with_mock_buses()
    first_goal = JointMap(hand).clamp(np.zeros(len(JOINTS))).goals
    servo = hand.servo(7)
    lo, hi = servo.calibration.min, servo.calibration.max
    start = dict(first_goal)
    start[7] = lo if first_goal[7] - lo > hi - first_goal[7] else hi  # the far end: a long ramp
    assert abs(start[7] - first_goal[7]) > 400
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock, positions=start) for n in hand.buses}
    bus = buses["main"]
    sleeps = []

    def sleep(dt):  # one sleep per cycle slot: servo 7 dies at the 5th ramp cycle
        sleeps.append(dt)
        if len(sleeps) == 5:
            bus.silence(7)
        clock.advance(dt)

    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})
    driver = Driver(
        hand, buses, ReplaySource(_still(), DT), config=DriveConfig(), log=log, clock=clock, sleep=sleep
    )
    with pytest.raises(DriveFaultError) as err:
        driver.run()
    log.close()
    assert err.value.servo_id == 7 and "stopped answering" in str(err.value)
    result = driver.result
    assert result.stopped_by == "fault" and result.cycles == 0
    # dead from ramp cycle 5; the stale limit is 0.1 s = 10 cycles at 100 Hz
    assert 10 <= result.ramp_cycles <= 5 + 11, result.ramp_cycles
    rows = read_csv_log(tmp_path / "drive.csv")
    phases = rows.column("phase")
    assert set(phases[:-1]) == {"ramp"} and phases[-1] == "stop"
    assert rows.column("event")[-1].startswith("fault: servo 7")
    assert not any(s.torque for sid, s in bus.mock_servos.items() if sid != 7)


@pytest.mark.timeout(5)
def test_signal_names_for_exit_messages():
    from bridge.guard import signal_name

    assert signal_name(signal.SIGHUP) == "SIGHUP"
    assert signal_name(0) == "signal 0"  # no name, and below the real-time range
    if hasattr(signal, "SIGRTMIN"):
        assert signal_name(signal.SIGRTMIN + 3) == "SIGRTMIN+3"
