"""The drive loop's details that mutation testing (tools/mutate.py bridge/drive.py) found untested:
a port lost mid-run, in-process (it was reached only by subprocess tests, which mutmut cannot
select per mutant), the text naming where torque is unconfirmed, and the branches of the loop whose
result no other test looked at. Mock buses in virtual time: deterministic and quick."""

from __future__ import annotations

import numpy as np
import pytest
from holds_helpers import update
from test_drive import Hooked  # wraps a source, calls hook(k) before cycle k

from bridge.buses.mock import ManualClock
from bridge.drive import (
    DriveConfig,
    DriveFaultError,
    Driver,
    PortLostError,
    _torque_text,
    bus_for,
)
from bridge.drivelog import DriveLogWriter, Targets
from bridge.errors import BusError, LogWriteError, PortError
from bridge.handfile import load_hand
from bridge.holds import SQUEEZE_RAD
from bridge.sources import ReplaySource
from sim.infra.csvlog import read_csv_log
from sim.names import JOINT_INDEX, JOINTS

DT = 0.01


def _targets(n=60, joint="index_proximal_x", lo=0.0, hi=1.2, phase="close"):
    q = np.zeros((n, len(JOINTS)))
    q[:, JOINT_INDEX[joint]] = np.linspace(lo, hi, n)
    return Targets("<test>", np.arange(n) * DT, q, [phase] * n, list(JOINTS))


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
    rows = read_csv_log(tmp_path / "drive.csv")  # the stop row still went in (only row 5 failed)
    assert rows.column("event")[-1] == "error: disk full; torque off"


def test_a_log_write_that_fails_names_the_servo_whose_torque_is_unconfirmed(tmp_path):
    from sim.infra.errors import OutputError

    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(), DT))
    calls = {"n": 0}
    real = driver._write_log

    def failing(record):
        calls["n"] += 1
        if calls["n"] == 5:
            bus.silence(7)  # it will not acknowledge its torque off
            raise OutputError("disk full")
        real(record)

    driver._write_log = failing
    with pytest.raises(LogWriteError) as err:
        driver.run()
    log.close()
    assert str(err.value) == (
        "disk full; the run was stopped, torque could not be confirmed off on servos "
        f"{driver.hand.servo(7).describe()}"
    )


# ---------------------------------------------------------------------- naming, reading, health


def _unit_driver(hand_name="amazinghand_left", thresholds=None, config=None, extra_servo=False):
    """A Driver on mock buses (not run): for calling its steps one at a time."""
    from dataclasses import replace

    from bridge.buses.mock import MockBus

    hand = load_hand(hand_name).with_mock_buses()
    if thresholds is not None:
        servos = tuple(replace(s, load_threshold=thresholds.get(s.id)) for s in hand.servos)
        hand = replace(hand, servos=servos)
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    if extra_servo:  # the bus knows one servo more than the hand: the driver reads only its own
        (name,) = hand.buses
        first = hand.servos[0]
        servos = {**{s.id: s.model for s in hand.servos}, 99: first.model}
        ranges = {**buses[name].safe_ranges, 99: buses[name].safe_ranges[first.id]}
        buses[name] = MockBus(name, servos=servos, safe_ranges=ranges, clock=clock)
    source = ReplaySource(_targets(), DT)
    return Driver(hand, buses, source, config=config, clock=clock, sleep=clock.advance)


def test_joints_of_a_coupled_servo_are_joined_with_plus():
    driver = _unit_driver("tendon5")
    assert driver.joints_of(2) == "index_proximal_x+index_intermediate_x+index_distal_x"


def test_a_fault_without_a_servo_names_none():
    driver = _unit_driver()
    err = driver._fault("the bus failed", None)
    assert isinstance(err, DriveFaultError)
    assert str(err) == "the bus failed" and err.servo_id is None and err.joint is None
    err = driver._fault("is hot", 12)
    assert str(err) == f"{driver.hand.servo(12).describe()}: is hot"
    assert err.servo_id == 12 and err.joint == "index_proximal_x+index_proximal_y"


@pytest.mark.parametrize(
    ("read_loads", "phase", "want"),
    [
        ("always", "approach", {11, 12, 13, 14, 15, 16, 17, 18}),
        ("contact", "close", {11, 13, 17}),  # only servos with a threshold, only while closing
        ("contact", "lift", set()),
        ("contact", "", set()),
        ("never", "close", set()),
    ],
)
def test_read_hands_on_the_loads_read_loads_asks_for(read_loads, phase, want):
    thresholds = {11: 300.0, 13: 250.0, 17: 300.0}
    driver = _unit_driver(thresholds=thresholds, config=DriveConfig(read_loads=read_loads))
    for bus in driver.buses.values():
        bus.open()
    read = driver._read(phase)
    assert set(read.ids) == set(driver.hand.ids)
    assert read.ok.all()
    assert {sid for sid, f in zip(read.ids, read.load_ok, strict=True) if f} == want
    # the start-up pose reads positions only, whatever read_loads says
    read = driver._read(phase, with_loads=False)
    assert set(read.ids) == set(driver.hand.ids) and read.ok.all() and not read.load_ok.any()


def test_read_asks_the_bus_for_the_hands_servos_only():
    driver = _unit_driver(extra_servo=True, config=DriveConfig(read_loads="always"))
    for bus in driver.buses.values():
        bus.open()
    read = driver._read("close")
    assert set(read.ids) == set(driver.hand.ids) and not read.errors
    assert read.ok.all() and read.load_ok.all()


def _reading(value=100, ok=True, fault=None):
    from bridge.buses.base import Reading

    return Reading(value, ok, 0.0 if ok else None, None if ok else "no reply (timeout)", fault=fault)


def _read_of(driver, readings, loads_ok=True):
    """A ``PresentRead`` of the unit driver's servos: ``readings`` {id: Reading} (the others fresh)."""
    from bridge.buses.present import PresentRead

    ids = driver.jointmap.ids
    rs = {sid: readings.get(sid, _reading()) for sid in ids}
    ok = np.array([rs[sid].ok for sid in ids], dtype=bool)
    pos = np.array([rs[sid].value if rs[sid].ok else 0 for sid in ids], dtype=np.int64)
    faults = {sid: r.fault for sid, r in rs.items() if r.ok and r.fault}
    errors = {sid: r.error for sid, r in rs.items() if not r.ok}
    times = np.array([0.0 if rs[sid].ok else np.nan for sid in ids])
    return PresentRead(
        ids, pos, np.zeros_like(pos), ok, ok & loads_ok, times, ok.astype(np.int64), faults, errors
    )


def _fresh_at(driver, times):
    """Set the drive's clock of the last fresh position of servos {id: time} (the others: none yet)."""
    driver._last_fresh[:] = np.nan
    for sid, t in times.items():
        driver._last_fresh[driver.jointmap.index[sid]] = t


def test_health_stops_on_a_fault_in_the_position_reading_alone():
    driver = _unit_driver()
    with pytest.raises(DriveFaultError, match=r"servo 12 .*hardware fault: overheating") as err:
        driver._check_health(_read_of(driver, {12: _reading(fault="overheating")}, loads_ok=False), 1.0)
    assert err.value.servo_id == 12


def test_health_stops_on_a_fault_reported_with_the_loads_too():
    # position and load come from one reply (the present block): its fault is the servo's
    driver = _unit_driver()
    with pytest.raises(DriveFaultError, match=r"servo 12 .*hardware fault: overload"):
        driver._check_health(_read_of(driver, {12: _reading(fault="overload")}), 1.0)
    assert driver._check_health(_read_of(driver, {}), 1.0) == ""


def test_health_warns_once_per_servo_and_fault():
    driver = _unit_driver(config=DriveConfig(on_fault="warn"))
    hot = _read_of(driver, {11: _reading(fault="overheating"), 12: _reading(fault="overload")})
    event = driver._check_health(hot, 1.0)
    d11, d12 = driver.hand.servo(11).describe(), driver.hand.servo(12).describe()
    assert event == (
        f"{d11}: hardware fault overheating (continuing: on_fault=warn); "
        f"{d12}: hardware fault overload (continuing: on_fault=warn)"
    )
    assert driver._check_health(hot, 1.1) == ""  # said once
    assert driver.result.warnings == event.split("; ")


# ---------------------------------------------------------------------- closing on contact


def _q(**joints):
    q = np.zeros(len(JOINTS))
    for name, value in joints.items():
        q[JOINT_INDEX[name]] = value
    return q


def test_a_load_at_the_threshold_holds_the_flexion_joints_only():
    driver = _unit_driver()
    q = _q(index_proximal_x=0.4, index_proximal_y=0.1)
    events = update(driver.holds, {}, {11: _reading(300)}, q)  # no position read: held where commanded
    assert list(driver.holds.holds) == ["index_proximal_x"]  # the spread joint goes on
    hold = driver.holds.holds["index_proximal_x"]
    assert (hold.servo_id, hold.at, hold.goal) == (11, 0.4, pytest.approx(0.4 + SQUEEZE_RAD))
    d11 = driver.hand.servo(11).describe()
    assert events == [f"contact: {d11} load 300 >= 300, index_proximal_x holds at 0.4000 rad"]
    # held once: a later, larger load does not move the hold or repeat the event
    assert update(driver.holds, {}, {11: _reading(-900), 12: _reading(-900)}, _q(index_proximal_x=0.9)) == []
    assert driver.holds.holds["index_proximal_x"].at == 0.4


def test_contact_looks_at_every_servo_past_one_below_its_threshold_or_unread():
    driver = _unit_driver(thresholds={11: 300.0, 12: None, 13: 300.0, 15: 300.0, 17: 300.0})
    q = _q(middle_proximal_x=0.5, ring_proximal_x=0.6, thumb_proximal_x=0.7)
    loads = {
        11: _reading(299),  # below: no hold
        12: _reading(900),  # no threshold: never holds
        # 13: no reading at all
        15: _reading(-300),  # a load either way
        16: _reading(900),  # not this servo's threshold (none)
        17: _reading(301),
    }
    events = update(driver.holds, {}, loads, q)
    assert {j: h.at for j, h in driver.holds.holds.items()} == {
        "ring_proximal_x": 0.6,
        "thumb_proximal_x": 0.7,
    }
    d15, d17 = driver.hand.servo(15).describe(), driver.hand.servo(17).describe()
    assert events == [
        f"contact: {d15} load -300 >= 300, ring_proximal_x holds at 0.6000 rad",
        f"contact: {d17} load 301 >= 300, thumb_proximal_x holds at 0.7000 rad",
    ]


def test_a_failed_load_read_never_holds_even_with_a_value():
    driver = _unit_driver()
    failed = _reading(900, ok=False)  # a value that is not fresh is not a load
    assert update(driver.holds, {}, {11: failed, 12: _reading(None)}, _q(index_proximal_x=0.4)) == []
    assert driver.holds.holds == {}


def test_holds_press_closing_and_leave_opening_and_unknown_joints_alone():
    from bridge.holds import Hold

    driver = _unit_driver()
    q = _q(index_proximal_x=0.8, middle_proximal_x=0.2)
    assert driver.holds.apply(q) is q  # nothing held: the same array
    driver.holds.holds = {"index_proximal_x": Hold(11, 0.55, 0.5), "middle_proximal_x": Hold(13, 0.35, 0.3)}
    out = driver.holds.apply(q)
    assert out[JOINT_INDEX["index_proximal_x"]] == 0.55  # the hold's goal, not the target
    assert out[JOINT_INDEX["middle_proximal_x"]] == 0.2  # opening is free, and ends that hold
    assert list(driver.holds.holds) == ["index_proximal_x"]
    assert q[JOINT_INDEX["index_proximal_x"]] == 0.8  # the target itself is not changed
    q[JOINT_INDEX["index_proximal_x"]] = np.nan
    assert np.isnan(driver.holds.apply(q)[JOINT_INDEX["index_proximal_x"]])  # no target stays none


def test_the_stop_row_is_timed_from_the_runs_start(tmp_path):
    hand = load_hand("mock25").with_mock_buses()
    clock = ManualClock(start=1000.0)
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})

    def hook(k):
        if k == 10:
            from bridge.guard import StopRequested

            raise StopRequested(15)

    source = Hooked(ReplaySource(_targets(), DT), hook)
    driver = Driver(hand, buses, source, log=log, clock=clock, sleep=clock.advance)
    with pytest.raises(KeyboardInterrupt):
        driver.run()
    log.close()
    rows = read_csv_log(tmp_path / "drive.csv")
    t = [float(x) for x in rows.column("t")]
    assert rows.column("phase")[-1] == "stop"
    assert t[-2] <= t[-1] < t[-2] + 0.05  # seconds since the start, as the rows before it


def test_port_lost_with_the_prefix_but_no_reason_keeps_the_message():
    driver = _unit_driver()
    gone = driver._port_lost(PortError("cannot use port /dev/x"), [])
    assert str(gone) == (
        "port /dev/ttyACM0 went away during the run (cannot use port /dev/x); torque is off on every servo"
    )


# ---------------------------------------------------------------------- stale servos, the start pose


def test_a_servo_not_yet_seen_fresh_is_not_stale():
    driver = _unit_driver()
    driver._check_stale(_read_of(driver, {11: _reading(None, ok=False)}), 5.0)  # no clock yet


def test_stale_at_the_limit_stops_and_names_how_long():
    driver = _unit_driver(config=DriveConfig(stale_limit_s=0.1))
    failed = _read_of(driver, {11: _reading(None, ok=False)})
    _fresh_at(driver, {11: 0.0})
    driver._check_stale(failed, 0.1 - 2e-9)  # just inside the limit (1 ns slack for float time)
    with pytest.raises(DriveFaultError) as err:
        driver._check_stale(failed, 0.1 - 1e-9)
    assert err.value.servo_id == 11
    _fresh_at(driver, {11: 1.0})
    with pytest.raises(DriveFaultError) as err:
        driver._check_stale(failed, 1.25)
    assert str(err.value) == (
        f"{driver.hand.servo(11).describe()}: stopped answering: no fresh position for 0.250 s "
        "(last error: no reply (timeout))"
    )
    driver._check_stale(_read_of(driver, {11: _reading()}), 9.0)  # a fresh reading is never stale


def test_the_start_pose_needs_every_servo_and_names_the_first_missing():
    driver = _unit_driver()
    bus = driver.buses["hand"]
    bus.open()
    bus.silence(14)
    bus.fail_reads(12, None, reason="checksum error")
    with pytest.raises(DriveFaultError) as err:
        driver._present_pose()
    assert err.value.servo_id == 12
    assert str(err.value) == (
        f"{driver.hand.servo(12).describe()}: no present position at start-up (checksum error)"
    )


def test_the_start_pose_starts_every_servos_stale_clock():
    driver = _unit_driver()
    bus = driver.buses["hand"]
    bus.open()
    driver.clock.advance(3.5)
    pose = driver._present_pose()
    assert pose == {sid: int(t) for sid, t in bus.positions_now().items()}
    assert all(type(v) is int for v in pose.values())
    assert driver._last_fresh.tolist() == [3.5] * len(driver.hand.ids)


# ---------------------------------------------------------------------- the log row, the clock


class _Rows:
    def __init__(self):
        self.records = []

    def write(self, record):
        self.records.append(record)


def test_a_cycle_row_carries_what_was_measured_and_blanks_failed_reads():
    driver = _unit_driver()
    driver.log = _Rows()
    driver._goals = {11: 500, 12: 510}
    q = _q(index_proximal_x=0.3)
    read = _read_of(driver, {11: _reading(501), 12: _reading(999, ok=False)})
    i11, i12 = driver.jointmap.index[11], driver.jointmap.index[12]
    read.positions[[i11, i12]] = 501, 999  # a value left where the read failed: never logged
    read.loads[[i11, i12]] = -20, 888
    driver._log(1.5, "close", q, read, 2.5, 0.7, "an event")
    (rec,) = driver.log.records
    assert (rec.t, rec.phase, rec.cycle_ms, rec.late_ms, rec.event) == (1.5, "close", 2.5, 0.7, "an event")
    assert rec.q is q and rec.goals == {11: 500, 12: 510}
    assert (rec.positions[11], rec.positions[12]) == (501, None)  # a failed read is never logged as a value
    assert (rec.loads[11], rec.loads[12]) == (-20, None)


def test_wait_sleeps_to_the_slot_and_reports_lateness():
    driver = _unit_driver(config=DriveConfig(realtime=True))
    slept = []
    driver.sleep = lambda s: (slept.append(s), driver.clock.advance(s))
    driver._t0 = 0.0
    assert driver._wait(5) == 0.0 and slept == [pytest.approx(0.05)]  # early: sleeps to the slot
    slept.clear()
    assert driver._wait(5) == 0.0 and slept == []  # on the slot: no sleep, not late
    driver.clock.advance(0.03)
    assert driver._wait(5) == pytest.approx(30.0) and slept == []  # 30 ms late


def test_wait_without_realtime_never_sleeps_and_is_never_late():
    driver = _unit_driver(config=DriveConfig(realtime=False))
    slept = []
    driver.sleep = slept.append
    driver._t0 = 0.0
    assert driver._wait(5) == 0.0 and slept == []
    driver.clock.advance(1.0)
    assert driver._wait(5) == 0.0 and slept == []


# ---------------------------------------------------------------------- the run's start


def test_a_first_target_without_a_joint_holds_that_servo_where_it_is(tmp_path):
    targets = _targets(n=20)
    targets.q[:, JOINT_INDEX["middle_proximal_x"]] = np.nan  # the source has no value for it
    driver, bus, log = _rig(tmp_path, ReplaySource(targets, DT))
    (middle,) = driver.hand.servos_of_joint("middle_proximal_x")
    start = bus.positions_now()[middle.id]
    result = driver.run()
    log.close()
    assert result.stopped_by == "end"
    goals = [w.values[middle.id] for w in bus.writes if w.register == "goal_position"]
    assert set(goals) == {start}


@pytest.mark.parametrize("fraction", [0.25, 0.5])
def test_the_start_ramp_moves_at_the_configured_fraction(tmp_path, fraction):
    from bridge.jointmap import JointMap

    targets = _targets(n=5, lo=1.0, hi=1.0)
    driver, bus, log = _rig(
        tmp_path, ReplaySource(targets, DT), config=DriveConfig(ramp_speed_fraction=fraction)
    )
    present = bus.positions_now()
    result = driver.run()
    log.close()
    jm = JointMap(driver.hand)
    first = jm.clamp(targets.q[0], hold=present).goals
    want = jm.start_ramp(present, first, DT, speed_fraction=fraction)
    assert result.ramp_cycles == len(want) - 1 > 1


def test_torque_goes_on_for_the_hands_servos_only(tmp_path):
    driver = _unit_driver("mock25", extra_servo=True)
    bus = driver.buses["main"]
    driver.run()
    on = {sid for w in bus.writes if w.register == "torque_enable" for sid, v in w.values.items() if v}
    assert on == set(driver.hand.ids)  # not servo 99, which the bus knows and the hand does not
    assert not bus.mock_servos[99].torque


class _Progress:
    def __init__(self):
        self.calls, self.ended = [], 0

    def update(self, k, total, phase):
        self.calls.append((k, total, phase))

    def done(self):
        self.ended += 1


def test_progress_counts_the_ramp_and_the_trajectory(tmp_path):
    hand = load_hand("mock25").with_mock_buses()
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})
    progress = _Progress()
    source = ReplaySource(_targets(n=10), DT)
    driver = Driver(hand, buses, source, log=log, progress=progress, clock=clock, sleep=clock.advance)
    result = driver.run()
    log.close()
    total = result.ramp_cycles + 10
    assert progress.calls[0] == (1, total, "ramp")
    assert progress.calls[-1] == (total, total, "close")
    assert [k for k, _, _ in progress.calls] == list(range(1, total + 1))
    assert progress.ended == 1


def test_progress_of_a_source_of_unknown_length_has_no_total(tmp_path):
    source = Hooked(ReplaySource(_targets(n=10), DT), lambda k: None)
    source.total = None  # a live stream
    driver, _, log = _rig(tmp_path, source)
    driver.progress = progress = _Progress()
    driver.run()
    log.close()
    assert progress.calls and all(total is None for _, total, _ in progress.calls)


# ---------------------------------------------------------------------- the cycles' rows and counts


class _TickClock(ManualClock):
    """Virtual time that also moves 1 ms at every reading of the clock: each cycle takes a whole
    number of milliseconds, so the cycle times logged are exact."""

    def __call__(self) -> float:
        self.now = round(self.now + 0.001, 9)
        return self.now


def test_ramp_and_trajectory_rows_are_timed_from_the_start_in_milliseconds(tmp_path):
    hand = load_hand("mock25").with_mock_buses()
    clock = _TickClock(start=1000.0)
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})
    driver = Driver(hand, buses, ReplaySource(_targets(n=10), DT), log=log, clock=clock, sleep=clock.advance)
    result = driver.run()
    log.close()
    rows = read_csv_log(tmp_path / "drive.csv")
    phases = rows.column("phase")
    assert phases.count("ramp") == result.ramp_cycles > 0 and phases.count("close") == 10
    t = [float(x) for x in rows.column("t")]
    assert 0.0 < t[0] < 0.1 and t == sorted(t) and t[-1] < 10.0  # from the run's start (1000 s)
    for ms in (float(x) for x in rows.column("cycle_ms")):
        assert 1.0 <= ms < 100.0 and abs(ms - round(ms)) < 1e-6  # whole clock ticks, in ms
    logged = [float(x) for x, p in zip(rows.column("cycle_ms"), phases, strict=True) if p == "close"]
    stats = result.cycle_ms
    assert stats.count == len(logged) and (stats.min, stats.max) == pytest.approx((min(logged), max(logged)))
    assert stats.mean == pytest.approx(sum(logged) / len(logged), abs=1e-6)


def test_a_warning_during_the_ramp_is_in_its_row(tmp_path):
    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(n=10), DT), config=DriveConfig(on_fault="warn"))
    bus.set_fault(4, "overheating")
    result = driver.run()
    log.close()
    rows = read_csv_log(tmp_path / "drive.csv")
    first = rows.column("event")[0]
    assert rows.column("phase")[0] == "ramp" and result.ramp_cycles > 0
    assert (
        first == f"{driver.hand.servo(4).describe()}: hardware fault overheating (continuing: on_fault=warn)"
    )


def test_limit_events_are_counted_over_the_whole_run(tmp_path):
    targets = _targets(n=20, lo=3.0, hi=3.0)  # beyond index_proximal_x's 1.6 rad: clamped every cycle
    driver, _, log = _rig(tmp_path, ReplaySource(targets, DT))
    result = driver.run()
    log.close()
    assert result.cycles == 20 and result.limit_events >= 20


def test_contact_mode_reads_the_loads_while_closing(tmp_path):
    hand = load_hand("amazinghand_left").with_mock_buses()
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})
    cfg = DriveConfig(read_loads="contact")
    source = ReplaySource(_targets(n=10, hi=0.5), DT)
    driver = Driver(hand, buses, source, config=cfg, log=log, clock=clock, sleep=clock.advance)
    driver.run()
    log.close()
    rows = read_csv_log(tmp_path / "drive.csv")
    closing = [
        load for load, p in zip(rows.column("load.11"), rows.column("phase"), strict=True) if p == "close"
    ]
    assert len(closing) == 10 and all(load != "" for load in closing)


def test_limit_events_are_logged_and_speed_limits_are_not(tmp_path):
    n = 20
    q = np.zeros((n, len(JOINTS)))
    q[:, JOINT_INDEX["index_proximal_x"]] = 3.0  # beyond its 1.6 rad every cycle: a joint limit
    q[:, JOINT_INDEX["ring_proximal_x"]] = 3.0  # and a second one
    q[::2, JOINT_INDEX["middle_proximal_x"]] = 1.5  # back and forth, faster than the speed limit
    targets = Targets("<test>", np.arange(n) * DT, q, ["close"] * n, list(JOINTS))
    driver, _, log = _rig(tmp_path, ReplaySource(targets, DT))
    result = driver.run()
    log.close()
    rows = read_csv_log(tmp_path / "drive.csv")
    events = [e for e, p in zip(rows.column("event"), rows.column("phase"), strict=True) if p == "close"]
    assert len(events) == n
    clamped = "joint limit: asked 3 rad, applied 1.6 rad"
    for e in events:
        assert e == f"servo 4 (index_proximal_x): {clamped}; servo 12 (ring_proximal_x): {clamped}"
    assert not any("middle_proximal_x" in e for e in events)  # speed limits are counted, not logged
    assert all("None" not in e for e in events)
    assert result.limit_events > n  # both kinds counted


@pytest.mark.parametrize("phase", ["approach", "close", "lift", "carry", "release"])
def test_contact_holds_are_looked_for_while_closing_lifting_and_carrying(tmp_path, phase):
    driver, _, log = _rig(tmp_path, ReplaySource(_targets(n=4, phase=phase), DT))
    calls = []
    driver.holds.update_arrays = lambda read, q: calls.append(q) or []
    driver.run()
    log.close()
    assert len(calls) == (4 if phase in ("close", "lift", "carry") else 0)


def test_read_failures_are_counted_over_the_run(tmp_path):
    holder = {}

    def hook(k):
        if k == 5:
            holder["bus"].fail_reads(7, count=3)

    driver, bus, log = _rig(tmp_path, Hooked(ReplaySource(_targets(n=20), DT), hook), retries=0)
    holder["bus"] = bus
    result = driver.run()
    log.close()
    assert result.stopped_by == "end" and result.read_failures == 3


# ---------------------------------------------------------------------- the start-up checks


def _start_fails(tmp_path, hand, change):
    """Run ``hand`` on mock buses after ``change(bus)``; returns the DriveFaultError and the bus."""
    clock = ManualClock()
    (name,) = hand.buses
    bus = bus_for(hand, name, clock=clock)
    change(bus)
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})
    driver = Driver(
        hand, {name: bus}, ReplaySource(_targets(), DT), log=log, clock=clock, sleep=clock.advance
    )
    with pytest.raises(DriveFaultError) as err:
        driver.run()
    log.close()
    # nothing but torque off sent: no goal, no torque on
    assert all(w.register == "torque_enable" and not any(w.values.values()) for w in bus.writes)
    assert read_csv_log(tmp_path / "drive.csv").rows == []  # and no log rows: the run never started
    return err.value


def test_a_servo_that_does_not_answer_its_ping_is_named(tmp_path):
    hand = load_hand("mock25").with_mock_buses()
    err = _start_fails(tmp_path, hand, lambda bus: bus.silence(7))
    assert str(err) == f"{hand.servo(7).describe()}: does not answer a ping on mock"
    assert err.servo_id == 7 and err.joint == "index_distal_x"


def test_a_servo_of_another_model_is_named_with_both_numbers(tmp_path):
    from bridge.servo_models import get_model

    hand = load_hand("mock25").with_mock_buses()

    def other(bus):
        bus.mock_servos[7].model = get_model("xm430-w350")

    err = _start_fails(tmp_path, hand, other)
    assert str(err) == (
        f"{hand.servo(7).describe()}: answers as model number 1020, but the hand file says xl330-m288 (1200)"
    )
    assert err.servo_id == 7


def test_a_model_without_a_public_number_asks_for_one(tmp_path):
    from dataclasses import replace

    from bridge.handfile import parse_hand

    base = load_hand("tendon5")
    hand = parse_hand(base.text.replace("model: sts3215", "model: sts3032"), "tendon5.yaml").with_mock_buses()
    assert hand.servo(1).model.model_number is None

    def answers(bus):
        for s in bus.mock_servos.values():
            s.model = replace(s.model, model_number=4242)  # what such a servo might answer

    err = _start_fails(tmp_path, hand, answers)
    assert str(err) == (
        f"{hand.servo(1).describe()}: answers as model number 4242, but no public source gives the model "
        "number of a sts3032; give it in the hand file's models: section "
        "(sts3032: {like: sts3032, model_number: 4242}) once you know the servo is one"
    )
    assert err.servo_id == 1


# ---------------------------------------------------------------------- how the run ended


class _Stalls(Hooked):
    """A live stream that stalls after ``n`` targets (``stop_reason``)."""

    def __init__(self, inner, n):
        super().__init__(inner, lambda k: None)
        self.n = n

    def next(self):
        if self.k >= self.n:
            self.stop_reason = "no frame for 0.5 s"
            return None
        return super().next()


def test_a_live_stream_that_stalls_ends_the_run_as_a_stream_stop(tmp_path):
    driver, bus, log = _rig(tmp_path, _Stalls(ReplaySource(_targets(), DT), 5))
    result = driver.run()
    log.close()
    assert result.stopped_by == "stream" and result.cycles == 5
    assert result.warnings == ["no frame for 0.5 s"]
    rows = read_csv_log(tmp_path / "drive.csv")
    assert rows.column("phase")[-1] == "stop"
    assert rows.column("event")[-1] == "stopped: no frame for 0.5 s; torque off"
    assert not any(s.torque for s in bus.mock_servos.values())


@pytest.mark.parametrize("wrapped", [False, True])
def test_a_signal_is_reported_as_a_signal_stop(tmp_path, wrapped):
    from bridge.guard import StopRequested

    def hook(k):
        if k == 3:
            try:
                raise StopRequested(15)
            except StopRequested as stop:
                if wrapped:  # as a C extension's callback surfaces it
                    raise SystemError("callback failed") from stop
                raise

    driver, _, log = _rig(tmp_path, Hooked(ReplaySource(_targets(), DT), hook))
    with pytest.raises(StopRequested):
        driver.run()
    log.close()
    assert driver.result.stopped_by == "signal"


def _raises_at(k_raise, err):
    def hook(k):
        if k == k_raise:
            raise err

    return hook


def test_a_bus_error_mid_run_is_a_fault_naming_the_servo(tmp_path):
    source = Hooked(ReplaySource(_targets(), DT), _raises_at(5, BusError("no status packet", servo_id=7)))
    driver, _, log = _rig(tmp_path, source)
    with pytest.raises(DriveFaultError) as err:
        driver.run()
    log.close()
    d7 = driver.hand.servo(7).describe()
    assert str(err.value) == f"{d7}: no status packet"
    assert err.value.servo_id == 7 and err.value.joint == "index_distal_x"
    assert isinstance(err.value.__cause__, BusError)
    assert driver.result.stopped_by == "fault"
    assert (
        read_csv_log(tmp_path / "drive.csv").column("event")[-1]
        == f"fault: {d7}: no status packet; torque off"
    )


def test_a_bus_error_of_a_servo_the_hand_does_not_have_names_none(tmp_path):
    source = Hooked(ReplaySource(_targets(), DT), _raises_at(5, BusError("stray reply", servo_id=200)))
    driver, _, log = _rig(tmp_path, source)
    with pytest.raises(DriveFaultError) as err:
        driver.run()
    log.close()
    assert str(err.value) == "stray reply" and err.value.servo_id is None


def test_another_bridge_error_mid_run_is_an_error_stop(tmp_path):
    from bridge.errors import SafetyError

    source = Hooked(ReplaySource(_targets(), DT), _raises_at(5, SafetyError("goal 9999 outside 0..4095")))
    driver, _, log = _rig(tmp_path, source)
    with pytest.raises(SafetyError):
        driver.run()
    log.close()
    assert driver.result.stopped_by == "error"
    assert (
        read_csv_log(tmp_path / "drive.csv").column("event")[-1]
        == "error: goal 9999 outside 0..4095; torque off"
    )


def test_driver_settings_are_checked_and_the_rate_sets_the_step():
    with pytest.raises(ValueError) as err:
        _unit_driver(config=DriveConfig(read_loads="sometimes"))
    assert str(err.value) == "read_loads must be always, contact or never, got 'sometimes'"
    for mode in ("always", "contact", "never"):
        _unit_driver(config=DriveConfig(read_loads=mode))
    assert _unit_driver(config=DriveConfig(rate_hz=50.0)).dt == pytest.approx(0.02)
    assert _unit_driver().dt == DT  # the source's own


def test_bus_for_gives_the_calibrated_ranges_and_the_retries():
    hand = load_hand("tendon5").with_mock_buses()
    bus = bus_for(hand, "hand")
    assert bus.safe_ranges == {s.id: (s.calibration.min, s.calibration.max) for s in hand.servos}
    assert bus.retries == 2
    assert bus_for(hand, "hand", retries=0).retries == 0


# ---------------------------------------------------------------------- servo health, the log's rows


def _health_driver(
    hand_name="mock25", every=3, config=None, log=None, n=12, source=None, obstacle=None, **limits
):
    """A Driver on mock buses (one bus) with the hand's health limits set (every ``every`` cycles)."""
    from dataclasses import replace

    from bridge.health import HealthLimits

    hand = load_hand(hand_name).with_mock_buses()
    hand = replace(hand, health=HealthLimits(every=every, **limits))
    clock = ManualClock()
    buses = {name: bus_for(hand, name, clock=clock, obstacle=obstacle) for name in hand.buses}
    source = source or ReplaySource(_targets(n), DT)
    driver = Driver(hand, buses, source, config=config, log=log, clock=clock, sleep=clock.advance)
    (bus,) = buses.values()
    return driver, bus


def _heat(bus, sid, celsius=None, decivolts=None):
    """Set what the mock servo's read-only health registers read (as its firmware would)."""
    if celsius is not None:
        bus._set(sid, "present_temperature", celsius)
    if decivolts is not None:
        bus._set(sid, "present_input_voltage", decivolts)


def test_a_servo_past_a_health_limit_stops_naming_it_and_the_reading():
    driver, bus = _health_driver(max_temperature=50.0)
    bus.open()
    _heat(bus, 6, celsius=70)
    with pytest.raises(DriveFaultError) as err:
        driver._check_servo_health(*driver._read_health())
    assert (
        str(err.value)
        == f"{driver.hand.servo(6).describe()}: temperature 70 °C > health.max_temperature 50 °C"
    )
    assert err.value.servo_id == 6


def test_health_warnings_are_said_once_per_servo_and_kind_whatever_the_value():
    driver, bus = _health_driver(config=DriveConfig(on_fault="warn"), max_temperature=50.0, min_voltage=6.0)
    bus.open()
    _heat(bus, 6, celsius=70)
    _heat(bus, 7, celsius=55)
    for sid in driver.hand.ids:
        _heat(bus, sid, decivolts=70)
    d6, d7 = driver.hand.servo(6).describe(), driver.hand.servo(7).describe()
    assert driver._check_servo_health(*driver._read_health()) == (
        f"{d6}: temperature 70 °C > health.max_temperature 50 °C (continuing: on_fault=warn); "
        f"{d7}: temperature 55 °C > health.max_temperature 50 °C (continuing: on_fault=warn)"
    )
    _heat(bus, 6, celsius=71)  # hotter still: the same kind, not said again
    assert driver._check_servo_health(*driver._read_health()) == ""
    _heat(bus, 6, decivolts=50)  # another kind on the same servo: said
    assert driver._check_servo_health(*driver._read_health()) == (
        f"{d6}: input voltage 5.0 V < health.min_voltage 6 V (continuing: on_fault=warn)"
    )
    assert len(driver.result.warnings) == 3


def test_health_is_read_for_the_hands_servos_only():
    driver = _unit_driver(extra_servo=True)
    for bus in driver.buses.values():
        bus.open()
    temperatures, volts = driver._read_health()
    assert set(temperatures) == set(volts) == set(driver.hand.ids)


class _Rows:
    """A drive log that keeps the records; with ``keep``, it also decides which rows are built."""

    def __init__(self, keep=None):
        self.records, self.asked = [], []
        if keep is not None:

            def ask(phase, event):
                self.asked.append((phase, event))
                return keep(phase, event)

            self.keep = ask

    def write(self, rec):
        self.records.append(rec)


def test_health_is_read_and_logged_every_n_cycles_of_the_trajectory():
    log = _Rows()
    driver, bus = _health_driver(every=3, log=log, n=12)
    bus.open()
    _heat(bus, 6, celsius=41, decivolts=72)
    result = driver.run()
    rows = [r for r in log.records if r.phase == "close"]
    assert len(rows) == result.cycles == 12
    read = [i for i, r in enumerate(rows) if r.temperatures is not None]
    assert read == [2, 5, 8, 11]  # the 3rd, 6th, ... cycle
    assert all(rows[i].volts is not None for i in read)
    assert all(r.volts is None for i, r in enumerate(rows) if i not in read)
    assert rows[2].temperatures[6] == 41 and rows[2].volts[6] == pytest.approx(7.2)
    assert set(rows[2].temperatures) == set(driver.hand.ids)


def test_a_servo_that_heats_up_during_the_run_stops_it():
    def hook(k):
        if k == 5:
            _heat(bus, 6, celsius=70)

    source = Hooked(ReplaySource(_targets(30), DT), hook)
    driver, bus = _health_driver(every=2, max_temperature=50.0, source=source)
    with pytest.raises(DriveFaultError, match=r"temperature 70 °C > health.max_temperature 50 °C"):
        driver.run()
    assert driver.result.stopped_by == "fault" and driver.result.cycles < 30


def test_a_log_that_leaves_rows_out_is_asked_each_cycle_and_its_rows_are_not_built():
    log = _Rows(keep=lambda phase, event: phase == "ramp")
    driver, _ = _health_driver(log=log, n=8)
    result = driver.run()
    assert [r.phase for r in log.records] == ["ramp"] * result.ramp_cycles
    assert log.asked[-8:] == [("close", "")] * 8  # each cycle's phase and event
    assert ("ramp", "") in log.asked


def test_the_rows_count_the_limits_and_ramp_rows_none():
    log = _Rows()
    source = ReplaySource(_targets(20, hi=3.0), DT)  # beyond the joint's upper limit
    driver, _ = _health_driver(log=log, source=source)
    result = driver.run()
    ramp = [r for r in log.records if r.phase == "ramp"]
    rows = [r for r in log.records if r.phase == "close"]
    assert ramp and all(r.limits == 0 for r in ramp)
    assert sum(r.limits for r in rows) == result.limit_events > 0


def test_the_measured_joints_are_the_solution_closest_to_the_command():
    from bridge.jointmap import JointMap

    log = _Rows()
    source = ReplaySource(_targets(20, joint="index_intermediate_x", hi=0.6), DT)
    driver, _ = _health_driver(hand_name="tendon5", log=log, source=source)
    driver.run()
    jm = JointMap(driver.hand)
    rows = [r for r in log.records if r.phase == "close"]
    differs = False
    for r in rows:
        want = jm.to_joints(r.positions, default=np.asarray(r.q))
        assert np.allclose(r.q_meas, want, equal_nan=True)
        differs |= not np.allclose(want, jm.to_joints(r.positions), equal_nan=True)
    assert differs  # the command decides the solution: not the least-norm one


def test_the_result_names_the_contacts_the_hand_sensed():
    from bridge.jointmap import JointMap

    hand = load_hand("mock25")
    sid = hand.servos_of_joint("index_proximal_x")[0].id
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX["index_proximal_x"]] = 0.3
    block = JointMap(hand).to_ticks(q)[sid]  # an object in the way at 0.3 rad
    driver, _ = _health_driver(n=60, obstacle=lambda proposed: {sid: block})
    result = driver.run()
    assert result.sensed_contacts == driver.holds.report()
    assert list(result.sensed_contacts) == [driver.hand.servo(sid).describe()]


def test_a_new_hardware_fault_on_a_servo_already_warned_is_said_too():
    driver = _unit_driver(config=DriveConfig(on_fault="warn"))
    d11 = driver.hand.servo(11).describe()
    assert driver._check_health(_read_of(driver, {11: _reading(fault="overheating")}), 1.0)
    assert driver._check_health(_read_of(driver, {11: _reading(fault="overload")}), 1.1) == (
        f"{d11}: hardware fault overload (continuing: on_fault=warn)"
    )
    assert driver._check_health(_read_of(driver, {11: _reading(fault="overload")}), 1.2) == ""


def test_a_hold_servo_is_named_as_holding():
    from test_extra_servos import HAND

    from bridge.handfile import parse_hand

    hand = parse_hand(HAND, "hand.yaml").with_mock_buses()
    clock = ManualClock()
    buses = {name: bus_for(hand, name, clock=clock) for name in hand.buses}
    driver = Driver(hand, buses, ReplaySource(_targets(), DT), clock=clock, sleep=clock.advance)
    assert driver.joints_of(3) == "(hold)" and driver.joints_of(2) == "index_proximal_x"


def test_a_setup_that_fails_stops_naming_the_servo_and_its_joints(monkeypatch):
    from bridge import servo_setup

    calls = []

    def failing(bus, servos):
        calls.append((bus, servos))
        raise servo_setup.SetupError("servo 12: return_delay_time reads 250, not 0", servo_id=12)

    monkeypatch.setattr(servo_setup, "apply_setup", failing)
    driver = _unit_driver()
    (name, bus) = next(iter(driver.buses.items()))
    bus.open()
    with pytest.raises(DriveFaultError) as err:
        driver._setup()
    assert calls == [(bus, driver.hand.servos_on(name))]
    assert str(err.value) == "servo 12: return_delay_time reads 250, not 0"  # the setup's own words
    assert err.value.servo_id == 12 and err.value.joint == "index_proximal_x+index_proximal_y"
    assert isinstance(err.value.__cause__, servo_setup.SetupError)
