"""The drive loop's details that mutation testing (tools/mutate.py bridge/drive.py) found untested:
a port lost mid-run, in-process (it was reached only by subprocess tests, which mutmut cannot
select per mutant), the text naming where torque is unconfirmed, and the branches of the loop whose
result no other test looked at. Mock buses in virtual time: deterministic and quick."""

from __future__ import annotations

import numpy as np
import pytest

from bridge.buses.mock import ManualClock
from bridge.drive import (
    DriveConfig,
    Driver,
    PortLostError,
    _torque_text,
    bus_for,
)
from bridge.drivelog import DriveLogWriter, Targets
from bridge.errors import BusError, LogWriteError, PortError
from bridge.handfile import load_hand
from bridge.sources import ReplaySource, Target, TargetSource
from sim.infra.csvlog import read_csv_log
from sim.names import JOINT_INDEX, JOINTS

DT = 0.01


def _targets(n=60, joint="index_proximal_x", lo=0.0, hi=1.2, phase="close"):
    q = np.zeros((n, len(JOINTS)))
    q[:, JOINT_INDEX[joint]] = np.linspace(lo, hi, n)
    return Targets("<test>", np.arange(n) * DT, q, [phase] * n, list(JOINTS))


class Hooked(TargetSource):
    """Wraps a source and calls hook(k) before cycle k (to inject faults mid-run)."""

    def __init__(self, inner, hook):
        self.inner, self.hook, self.k = inner, hook, 0
        self.dt, self.total, self.description = inner.dt, inner.total, "hooked"

    def next(self) -> Target | None:
        self.hook(self.k)
        self.k += 1
        return self.inner.next()


def _rig(tmp_path, source, hand="mock25", config=None, log=True, **bus_kw):
    hand = load_hand(hand).with_mock_buses()
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock, **bus_kw) for n in hand.buses}
    writer = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True}) if log else None
    cfg = config or DriveConfig()
    driver = Driver(hand, buses, source, config=cfg, log=writer, clock=clock, sleep=clock.advance)
    return driver, buses["main"], writer


def _vanish_at(tmp_path, k_lost, **kw):
    holder = {}

    def hook(k):
        if k == k_lost:
            holder["bus"].vanish()

    driver, bus, log = _rig(tmp_path, Hooked(ReplaySource(_targets(), DT), hook), **kw)
    holder["bus"] = bus
    return driver, bus, log


# ---------------------------------------------------------------------- a port lost mid-run


def test_a_port_lost_mid_run_names_the_port_the_reason_and_every_unconfirmed_servo(tmp_path):
    driver, bus, log = _vanish_at(tmp_path, 20)
    with pytest.raises(PortLostError) as err:
        driver.run()
    log.close()
    hand = driver.hand
    every = ", ".join(hand.servo(i).describe() for i in sorted(hand.ids))
    want = (
        "port mock went away during the run (Input/output error -- was the adapter unplugged?); "
        f"torque could not be confirmed off on servos {every}"
    )
    assert str(err.value) == want
    assert isinstance(err.value.__cause__, PortError)
    result = driver.result
    assert result.stopped_by == "fault"
    assert len(result.torque_off_failures) == len(hand.ids)
    assert result.torque_off_failures[0].startswith("servo 1: torque not turned off: cannot use port mock")
    rows = read_csv_log(tmp_path / "drive.csv")
    assert rows.column("phase")[-1] == "stop"
    assert rows.column("event")[-1] == f"fault: {want}; torque off FAILED on {len(hand.ids)} servo(s)"
    assert not bus.is_open  # closed on the way out


def test_a_port_that_cannot_be_opened_is_not_a_port_lost(tmp_path):
    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(), DT), open_error="missing")
    with pytest.raises(PortError) as err:
        driver.run()
    log.close()
    assert not isinstance(err.value, PortLostError)
    assert str(err.value).startswith("cannot use port mock: No such file or directory")
    assert driver.result.stopped_by == "error"
    assert bus.writes == []
    assert read_csv_log(tmp_path / "drive.csv").rows == []  # never started: no row at all


def _driver(tmp_path):
    return _rig(tmp_path, ReplaySource(_targets(), DT), log=False)[0]


def test_port_lost_takes_the_port_from_the_error_and_the_reason_after_the_prefix(tmp_path):
    driver = _driver(tmp_path)
    err = PortError("cannot use port /dev/ttyUSB7: Input/output error: twice")
    err.port = "/dev/ttyUSB7"
    gone = driver._port_lost(err, [])
    assert isinstance(gone, PortLostError)
    assert str(gone) == (
        "port /dev/ttyUSB7 went away during the run (Input/output error: twice); torque is off on every servo"
    )


def test_port_lost_without_a_port_names_the_closed_bus_or_says_the_port(tmp_path):
    driver = _driver(tmp_path)
    bus = driver.buses["main"]
    err = PortError("the line went dead")  # no port attribute, no "cannot use port" prefix
    assert not bus.is_open
    assert str(driver._port_lost(err, [])) == (
        "port mock went away during the run (the line went dead); torque is off on every servo"
    )
    bus.open()
    try:
        assert str(driver._port_lost(err, [])) == (
            "port the port went away during the run (the line went dead); torque is off on every servo"
        )
    finally:
        bus.close()


def test_port_lost_names_the_first_closed_bus_of_several(tmp_path):
    driver = _driver(tmp_path)
    hand = driver.hand
    clock = ManualClock()
    first = bus_for(hand, "main", clock=clock)
    second = bus_for(hand, "main", clock=clock)
    second.port = "second"
    first.open()
    driver.buses = {"a": first, "b": second}
    try:
        assert "port second went away" in str(driver._port_lost(PortError("x"), []))
    finally:
        first.close()


def test_port_lost_keeps_a_message_that_only_contains_the_prefix(tmp_path):
    driver = _driver(tmp_path)
    err = PortError("while reading: cannot use port x: gone")
    assert "(while reading: cannot use port x: gone)" in str(driver._port_lost(err, []))


# ---------------------------------------------------------------------- where torque is unconfirmed


def test_torque_text_with_no_failures_says_off_everywhere():
    hand = load_hand("tendon5")
    assert _torque_text(hand, []) == "torque is off on every servo"


def test_torque_text_names_the_failed_servos_once_in_id_order():
    hand = load_hand("tendon5")
    ids = sorted(hand.ids)
    a, b = ids[2], ids[0]
    failures = [BusError("x", servo_id=a), BusError("y", servo_id=b), BusError("z", servo_id=a)]
    want = "torque could not be confirmed off on servos " + ", ".join(
        hand.servo(i).describe() for i in (b, a)
    )
    assert _torque_text(hand, failures) == want


def test_torque_text_without_a_servo_to_blame_names_every_servo():
    hand = load_hand("tendon5")
    every = "torque could not be confirmed off on servos " + ", ".join(
        hand.servo(i).describe() for i in hand.ids
    )
    assert _torque_text(hand, [RuntimeError("the bus is gone")]) == every
    assert _torque_text(hand, [BusError("not ours", servo_id=200)]) == every
    assert _torque_text(hand, [BusError("no id")]) == every


def test_torque_text_ignores_a_failure_of_an_unknown_servo_next_to_a_known_one():
    hand = load_hand("tendon5")
    sid = sorted(hand.ids)[1]
    failures = [BusError("stray", servo_id=200), RuntimeError("plain"), BusError("x", servo_id=sid)]
    assert _torque_text(hand, failures) == (
        f"torque could not be confirmed off on servos {hand.servo(sid).describe()}"
    )


def test_a_log_write_that_fails_says_where_torque_is(tmp_path):
    from sim.infra.errors import OutputError

    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(), DT))
    calls = {"n": 0}
    real = driver._write_log

    def failing(record):
        calls["n"] += 1
        if calls["n"] == 5:
            raise OutputError("disk full")
        real(record)

    driver._write_log = failing
    with pytest.raises(LogWriteError) as err:
        driver.run()
    log.close()
    assert str(err.value) == "disk full; the run was stopped, torque is off on every servo"
    assert err.value.__cause__ is None and err.value.__suppress_context__
    assert driver.result.stopped_by == "error"
    assert not any(s.torque for s in bus.mock_servos.values())
