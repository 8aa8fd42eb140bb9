"""The drive loop on mock buses: follows targets, never exceeds limits, starts without a jump, closes
on contact by load, and stops safely (torque off, last log row) on every kind of failure."""

import itertools

import numpy as np
import pytest

from bridge.buses.mock import ManualClock
from bridge.drive import DriveConfig, DriveFaultError, Driver, bus_for
from bridge.drivelog import DriveLogWriter, Targets
from bridge.guard import StopRequested
from bridge.handfile import load_hand
from bridge.jointmap import JointMap
from bridge.sources import ReplaySource, Target, TargetSource
from sim.infra.csvlog import read_csv_log
from sim.names import JOINT_INDEX, JOINTS

DT = 0.01


def _targets(n=100, joint="index_proximal_x", lo=0.0, hi=1.2):
    q = np.zeros((n, len(JOINTS)))
    q[:, JOINT_INDEX[joint]] = np.linspace(lo, hi, n)
    return Targets("<test>", np.arange(n) * DT, q, ["close"] * n, list(JOINTS))


class Hooked(TargetSource):
    """Wraps a source and calls hook(k) before cycle k (to inject faults mid-run)."""

    def __init__(self, inner, hook):
        self.inner, self.hook, self.k = inner, hook, 0
        self.dt, self.total, self.description = inner.dt, inner.total, "hooked"

    def next(self) -> Target | None:
        self.hook(self.k)
        self.k += 1
        return self.inner.next()


def _rig(tmp_path, source, hand="mock25", config=None, **bus_kw):
    hand = load_hand(hand).with_mock_buses()
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock, **bus_kw) for n in hand.buses}
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})
    cfg = config or DriveConfig()
    driver = Driver(hand, buses, source, config=cfg, log=log, clock=clock, sleep=clock.advance)
    return driver, buses["main"], log


def test_follows_a_trajectory_within_limits_and_ends_with_torque_off(tmp_path):
    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(), DT))
    result = driver.run()
    log.close()
    assert result.stopped_by == "end" and result.cycles == 100
    jm = JointMap(driver.hand)
    step = jm.max_step(DT)
    goals = [w.values for w in bus.writes if w.register == "goal_position"]
    for prev, cur in itertools.pairwise(goals):
        for sid, v in cur.items():
            lo, hi = bus.safe_ranges[sid]
            assert lo <= v <= hi
            assert abs(v - prev[sid]) <= step[sid]
    # the index servo reached the last target (1.2 rad is inside its joint limits)
    index = driver.hand.servos_of_joint("index_proximal_x")[0].id
    want = jm.to_ticks(_targets().q[-1])[index]
    assert abs(bus.positions_now()[index] - want) <= step[index]
    assert not any(s.torque for s in bus.mock_servos.values())
    rows = read_csv_log(tmp_path / "drive.csv")
    assert len(rows.rows) == result.cycles + result.ramp_cycles
    assert set(rows.column(f"ok.{index}")) == {"1"}


def test_torque_goes_on_only_after_the_present_pose_is_the_goal(tmp_path):
    start = {sid: 2000 + sid for sid in range(1, 26)}
    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(), DT), positions=start)
    driver.run()
    log.close()
    kinds = [(w.register, w.values) for w in bus.writes]
    first_torque = next(i for i, (r, v) in enumerate(kinds) if r == "torque_enable" and 1 in v.values())
    goal_before = [v for r, v in kinds[:first_torque] if r == "goal_position"]
    assert goal_before and goal_before[-1] == {sid: start[sid] for sid in goal_before[-1]}


def test_a_servo_that_stops_answering_stops_the_run_naming_it(tmp_path):
    silenced = {}

    def hook(k):
        if k == 30:
            silenced["bus"].silence(7)

    driver, bus, log = _rig(tmp_path, Hooked(ReplaySource(_targets(), DT), hook))
    silenced["bus"] = bus
    with pytest.raises(DriveFaultError) as err:
        driver.run()
    log.close()
    assert err.value.servo_id == 7
    assert "servo 7" in str(err.value) and err.value.joint == "index_distal_x"
    assert "stopped answering" in str(err.value)
    others = [s for sid, s in bus.mock_servos.items() if sid != 7]
    assert not any(s.torque for s in others)
    rows = read_csv_log(tmp_path / "drive.csv")
    assert rows.column("phase")[-1] == "stop"
    assert rows.column("event")[-1].startswith("fault: servo 7")
    # bounded: the stale limit is 0.1 s = 10 cycles at 100 Hz
    assert len(rows.rows) <= driver.result.ramp_cycles + 30 + 12
    # a failed read is never logged as fresh
    ok7 = rows.column("ok.7")
    assert "0" in ok7 and all(p == "" for p, ok in zip(rows.column("pos.7"), ok7, strict=True) if ok == "0")


@pytest.mark.parametrize("policy", ["stop", "warn"])
def test_overload_stops_or_warns(tmp_path, policy):
    holder = {}

    def hook(k):
        if k == 20:
            holder["bus"].set_fault(4, "overload")

    driver, bus, log = _rig(
        tmp_path, Hooked(ReplaySource(_targets(), DT), hook), config=DriveConfig(on_fault=policy)
    )
    holder["bus"] = bus
    if policy == "stop":
        with pytest.raises(DriveFaultError, match=r"servo 4 .*overload") as err:
            driver.run()
        assert err.value.servo_id == 4
    else:
        result = driver.run()
        assert result.stopped_by == "end"
        assert any("servo 4" in w and "overload" in w for w in result.warnings)
    log.close()
    assert not any(s.torque for s in bus.mock_servos.values())


def test_stop_request_turns_torque_off_and_completes_the_log(tmp_path):
    def hook(k):
        if k == 25:
            raise StopRequested(15)

    driver, bus, log = _rig(tmp_path, Hooked(ReplaySource(_targets(), DT), hook))
    with pytest.raises(StopRequested):
        driver.run()
    log.close()
    assert not any(s.torque for s in bus.mock_servos.values())
    rows = read_csv_log(tmp_path / "drive.csv")
    assert rows.warnings == []
    assert rows.column("event")[-1] == "stopped by SIGTERM; torque off"


def test_a_signal_wrapped_in_a_system_error_is_still_a_stop(tmp_path):
    """A signal handler raising inside a C extension's Python callback surfaces as a SystemError
    caused by the StopRequested; the drive still reports the signal, not a crash."""

    def hook(k):
        if k == 25:
            try:
                raise StopRequested(15)
            except StopRequested as stop:
                raise SystemError("<callback> returned a result with an exception set") from stop

    driver, bus, log = _rig(tmp_path, Hooked(ReplaySource(_targets(), DT), hook))
    with pytest.raises(StopRequested) as err:
        driver.run()
    assert err.value.signum == 15
    log.close()
    assert not any(s.torque for s in bus.mock_servos.values())
    assert read_csv_log(tmp_path / "drive.csv").column("event")[-1] == "stopped by SIGTERM; torque off"


def test_a_plain_system_error_is_not_taken_for_a_stop(tmp_path):
    def hook(k):
        if k == 25:
            raise SystemError("a real bug")

    driver, bus, log = _rig(tmp_path, Hooked(ReplaySource(_targets(), DT), hook))
    with pytest.raises(SystemError, match="a real bug"):
        driver.run()
    log.close()
    assert not any(s.torque for s in bus.mock_servos.values())


def test_closing_stops_when_the_load_passes_the_threshold(tmp_path):
    jm = JointMap(load_hand("mock25"))
    index = jm.hand.servos_of_joint("index_proximal_x")[0]
    q_block = np.zeros(len(JOINTS))
    q_block[JOINT_INDEX["index_proximal_x"]] = 0.5
    block_tick = jm.to_ticks(q_block)[index.id]

    def obstacle(proposed):
        return {sid: (block_tick if sid == index.id else None) for sid in proposed}

    # the finger starts open (below the block) and closes toward 1.2 rad
    start = {index.id: jm.to_ticks(np.zeros(len(JOINTS)))[index.id]}
    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(), DT), obstacle=obstacle, positions=start)
    result = driver.run()
    log.close()
    assert "index_proximal_x" in result.held_joints
    held = result.held_joints["index_proximal_x"]
    assert 0.45 < held < 0.7  # stopped near the block, not at the 1.2 rad target
    last_goal = [w.values[index.id] for w in bus.writes if w.register == "goal_position"][-1]
    assert last_goal < jm.to_ticks(_targets().q[-1])[index.id]
    events = read_csv_log(tmp_path / "drive.csv").column("event")
    assert any(e.startswith(f"contact: servo {index.id}") for e in events)


def test_a_missing_port_is_one_error_and_nothing_is_sent(tmp_path):
    from bridge.errors import PortError

    driver, bus, log = _rig(tmp_path, ReplaySource(_targets(), DT), open_error="busy")
    with pytest.raises(PortError, match="busy"):
        driver.run()
    log.close()
    assert bus.writes == []
