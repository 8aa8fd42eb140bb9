"""Closing on contact by load (bridge.holds) and what goes back into the simulation: a dry-run whose
mock object is larger than the simulated one stops the fingers early by load, the simulation holds
those joints at the measured angles with their phalanges in contact, and the log's q_meas columns
give the joints the servos reached."""

import numpy as np
import pytest
from holds_helpers import update

from bridge.buses.base import Reading
from bridge.buses.mock import ManualClock
from bridge.drive import DriveConfig, Driver, bus_for
from bridge.drivelog import DriveLogWriter, Targets
from bridge.handfile import load_hand
from bridge.holds import RELEASE_FRACTION, SQUEEZE_RAD, ContactHolds
from bridge.jointmap import JointMap
from bridge.obstacle import SimObstacle, carried_particles
from bridge.sources import ReplaySource, SimulationSource
from sim.infra.csvlog import read_csv_log
from sim.names import HAND_PARTICLES, JOINT_INDEX, JOINTS
from sim.scenario import load_scenario

IDX = JOINT_INDEX["index_proximal_x"]


def _holds(hand="mock25"):
    h = load_hand(hand)
    return h, ContactHolds(h, JointMap(h))


def _fresh(values):
    return {sid: Reading(v, True, 0.0) for sid, v in values.items()}


def test_a_load_over_the_threshold_holds_at_the_measured_angle_and_presses_beyond_it():
    hand, holds = _holds()
    servo = hand.servos_of_joint("index_proximal_x")[0]
    jm = JointMap(hand)
    q = np.zeros(len(JOINTS))
    q[IDX] = 0.6
    measured_q = q.copy()
    measured_q[IDX] = 0.5
    positions = _fresh(jm.to_ticks(measured_q))
    events = update(holds, positions, _fresh({servo.id: servo.load_threshold}), q)
    assert len(events) == 1 and events[0].startswith(f"contact: servo {servo.id}")
    held, touched = holds.sensed()
    assert held["index_proximal_x"] == pytest.approx(0.5, abs=jm.rad_per_tick[0] * 2)
    assert touched == sorted(carried_particles("index_proximal_x"))
    sent = holds.apply(np.where(np.arange(len(JOINTS)) == IDX, held["index_proximal_x"], 0.0))
    assert sent[IDX] == pytest.approx(max(0.6, held["index_proximal_x"] + SQUEEZE_RAD))


def test_a_failed_load_read_decides_nothing_and_a_fallen_load_ends_the_hold():
    hand, holds = _holds()
    servo = hand.servos_of_joint("index_proximal_x")[0]
    q = np.zeros(len(JOINTS))
    q[IDX] = 0.6
    positions = _fresh(JointMap(hand).to_ticks(q))
    assert update(holds, positions, {servo.id: Reading(None, False, None, error="no reply")}, q) == []
    update(holds, positions, _fresh({servo.id: servo.load_threshold}), q)
    stale = {servo.id: Reading(None, False, None, error="no reply")}
    assert update(holds, positions, stale, q) == [] and "index_proximal_x" in holds.holds
    # just above the release level: still held; below it: free, and said so
    assert update(holds, positions, _fresh({servo.id: RELEASE_FRACTION * servo.load_threshold}), q) == []
    events = update(holds, positions, _fresh({servo.id: RELEASE_FRACTION * servo.load_threshold - 1}), q)
    assert events and events[0].startswith("contact released") and not holds.holds
    assert holds.report() == {servo.describe(): {"index_proximal_x": pytest.approx(0.6, abs=1e-3)}}


def test_a_source_that_opens_the_finger_ends_the_hold():
    hand, holds = _holds()
    servo = hand.servos_of_joint("index_proximal_x")[0]
    q = np.zeros(len(JOINTS))
    q[IDX] = 0.6
    update(holds, _fresh(JointMap(hand).to_ticks(q)), _fresh({servo.id: servo.load_threshold}), q)
    at = holds.holds["index_proximal_x"].at
    q[IDX] = at - 0.0005  # within the tolerance: still held, pressing
    assert holds.apply(q)[IDX] > at
    q[IDX] = at - 0.01  # the release phase opens it
    assert holds.apply(q)[IDX] == q[IDX] and not holds.holds


class Watched(SimulationSource):
    """A simulation source that keeps, after every step, its joints and contact flags."""

    def __init__(self, scenario):
        super().__init__(scenario)
        self.rows = []

    def next(self):
        target = super().next()
        s = self.state
        self.rows.append((s.phase[0], s.q[0].copy(), s.collided[0].copy(), s.gap[0].copy()))
        return target


def _dry_run(tmp_path, hand_name, margin, source):
    hand = load_hand(hand_name).with_mock_buses()
    clock = ManualClock()
    live = isinstance(source, SimulationSource)
    obstacle = SimObstacle(JointMap(hand), source, margin=margin) if live else None
    buses = {n: bus_for(hand, n, clock=clock, obstacle=obstacle) for n in hand.buses}
    log = DriveLogWriter(tmp_path / "d.csv", hand.ids, {}, measured_joints=hand.mapped_joints)
    with log:
        driver = Driver(hand, buses, source, config=DriveConfig(), log=log, clock=clock, sleep=clock.advance)
        result = driver.run()
    return hand, result, read_csv_log(tmp_path / "d.csv")


@pytest.mark.parametrize("hand_name", ["mock25", "tendon5"])
def test_a_bigger_real_object_stops_the_fingers_by_load_and_the_simulation_makes_that_grasp(
    tmp_path, hand_name
):
    scenario = load_scenario("default")
    own = Watched(scenario)
    (tmp_path / "own").mkdir()
    _dry_run(tmp_path / "own", hand_name, 0.0, own)
    source = Watched(scenario)
    _hand, result, log = _dry_run(tmp_path, hand_name, 0.004, source)
    assert result.sensed_contacts and result.held_joints
    own_close = max(r[1][IDX] for r in own.rows)
    if "index_proximal_x" in result.held_joints:  # stopped early: short of the simulation's own contact
        assert result.held_joints["index_proximal_x"] < own_close - 0.02
    touched = sorted({i for j in result.held_joints for i in carried_particles(j)})
    # from the cycle after each hold to the end of holding, the simulation keeps the joint at the
    # measured angle and counts its phalanges in contact, although they are short of the object
    last = max(k for k, r in enumerate(source.rows) if r[0] in (1, 2, 3))
    for j, at in result.held_joints.items():
        k0 = next(k for k, r in enumerate(source.rows) if abs(r[1][JOINT_INDEX[j]] - at) < 1e-12)
        for _phase, q, _col, _gap in source.rows[k0 + 1 : last + 1]:
            assert q[JOINT_INDEX[j]] == at
    _phase, _q, col, gap = source.rows[last]
    assert all(col[i] for i in touched)
    assert any(gap[i] > 0.002 for i in touched)  # sensed, not simulated: the real object is bigger
    m = source.metrics()
    assert m.max_penetration < 1e-3 and m.grasped and m.lifted
    events = [e for e in log.column("event") if e.startswith("contact:")]
    assert events and all("holds at" in e for e in events)
    names = {HAND_PARTICLES[i] for i in touched}
    assert any(n.startswith("thumb") for n in names) or hand_name == "tendon5"


@pytest.mark.parametrize("hand_name", ["differential8", "tendon5"])
def test_q_meas_recovers_random_commanded_joints_on_coupled_hands(tmp_path, hand_name):
    """Random targets within the joint limits, each held 1 s: at the end of each hold the servos
    have arrived, and q_meas gives the commanded joints back within the joint map's resolution."""
    hand = load_hand(hand_name)
    rng = np.random.default_rng(12)
    joints = hand.mapped_joints
    n_targets, hold = 5, 100
    q = np.zeros((n_targets * hold, len(JOINTS)))
    for k in range(n_targets):
        for j in joints:
            lo, hi = hand.joint_limits[j]
            span = hi - lo
            q[k * hold : (k + 1) * hold, JOINT_INDEX[j]] = rng.uniform(lo + 0.3 * span, hi - 0.3 * span)
    targets = Targets("<random>", np.arange(len(q)) * 0.01, q, ["replay"] * len(q), list(JOINTS))
    _hand, result, log = _dry_run(tmp_path, hand_name, 0.0, ReplaySource(targets, 0.01))
    assert result.stopped_by == "end"
    jm = JointMap(hand)
    resolution = 2 * float(np.max(jm.rad_per_tick)) * float(np.max(np.abs(np.linalg.pinv(jm.A))))
    rows = log.rows
    cols = {c: i for i, c in enumerate(log.columns)}
    phase = log.column("phase")
    replay = [i for i, p in enumerate(phase) if p == "replay"]
    for k in range(n_targets):
        row = rows[replay[(k + 1) * hold - 1]]
        for j in joints:
            got = float(row[cols[f"q_meas.{j}"]])
            assert got == pytest.approx(q[k * hold, JOINT_INDEX[j]], abs=resolution), (k, j)
    assert not any(c.startswith("q_meas.") and c[7:] not in joints for c in cols)


def test_a_failed_read_leaves_q_meas_empty_never_an_old_value(tmp_path):
    from bridge.buses.mock import MockBus

    hand = load_hand("mock25")
    n = 40
    q = np.zeros((n, len(JOINTS)))
    q[:, IDX] = np.linspace(0.0, 0.8, n)
    targets = Targets("<t>", np.arange(n) * 0.01, q, ["replay"] * n, list(JOINTS))
    mock = load_hand("mock25").with_mock_buses()
    clock = ManualClock()
    buses = {name: bus_for(mock, name, clock=clock) for name in mock.buses}
    bus = buses["main"]
    assert isinstance(bus, MockBus)
    index = hand.servos_of_joint("index_proximal_x")[0].id

    class Failing(ReplaySource):
        def next(self):
            target = super().next()
            if self._k == 20:
                bus.fail_reads(index, count=5)
            return target

    log = DriveLogWriter(tmp_path / "f.csv", mock.ids, {}, measured_joints=mock.mapped_joints)
    with log:
        Driver(mock, buses, Failing(targets, 0.01), log=log, clock=clock, sleep=clock.advance).run()
    rows = read_csv_log(tmp_path / "f.csv")
    ok, meas = rows.column(f"ok.{index}"), rows.column("q_meas.index_proximal_x")
    assert "0" in ok
    for o, v in zip(ok, meas, strict=True):
        if o == "0":
            assert v == ""
        elif o == "1":
            assert v != ""


def test_a_recording_driven_dry_run_takes_the_sensed_contacts_too(tmp_path):
    """The motion-capture source is the same simulation source: a recorded grasp on a bigger real
    object is stopped by load, and the simulation holds those joints and counts their phalanges in
    contact until the recorded hand lets go."""
    from sim.scenario import with_overrides

    scenario = with_overrides(load_scenario("default"), {"motion.file": "grasp_joints.csv"})
    source = Watched(scenario)
    _hand, result, _log = _dry_run(tmp_path, "mock25", 0.004, source)
    assert result.sensed_contacts and result.held_joints
    # the thumb is held: a stretch of the grasp where its joint stays put and its phalanges count as
    # in contact while the simulated object is millimetres away from them (the real one is bigger)
    j = "thumb_proximal_x"
    assert j in result.held_joints
    carried = carried_particles(j)
    sensed = [
        k
        for k, (phase, _q, col, gap) in enumerate(source.rows)
        if phase != 4 and all(col[i] for i in carried) and min(gap[i] for i in carried) > 0.002
    ]
    assert len(sensed) > 10
    angles = {source.rows[k][1][JOINT_INDEX[j]] for k in sensed}
    assert len(angles) <= 3  # held at the measured angle (a hold that ends and comes again moves it)
    assert source.metrics().max_penetration < 1e-3


# ---------------------------------------------------------------------- what mutation testing found


def test_a_servo_already_holding_does_not_keep_the_next_one_from_holding():
    hand, holds = _holds()
    first, later = hand.servo(4), hand.servo(8)  # index_proximal_x, then middle_proximal_x
    q = np.zeros(len(JOINTS))
    positions = _fresh(JointMap(hand).to_ticks(q))
    update(holds, positions, _fresh({first.id: first.load_threshold}), q)
    events = update(holds, positions, _fresh({first.id: 400.0, later.id: 400.0}), q)
    assert len(events) == 1 and events[0].startswith(f"contact: servo {later.id}")
    assert set(holds.holds) == {"index_proximal_x", "middle_proximal_x"}


def _tendon_holds():
    """mock25 with servo 4 pulling a tendon over two flexion joints (index proximal and
    intermediate; servo 6 left out)."""
    from dataclasses import replace

    hand = load_hand("mock25")
    tendon = {"index_proximal_x": 1.0, "index_intermediate_x": 1.0}
    servos = tuple(replace(s, joints=tendon) if s.id == 4 else s for s in hand.servos if s.id != 6)
    hand = replace(hand, servos=servos)
    return hand, ContactHolds(hand, JointMap(hand))


def test_a_release_names_the_level_and_every_joint_it_frees():
    hand, holds = _tendon_holds()
    servo = hand.servo(4)
    q = np.zeros(len(JOINTS))
    positions = _fresh(JointMap(hand).to_ticks(q))
    assert len(update(holds, positions, _fresh({4: 300.0}), q)) == 2  # one event per joint held
    assert update(holds, positions, _fresh({4: 149.0}), q) == [
        f"contact released: {servo.describe()} load 149.0 < 150, index_proximal_x, index_intermediate_x free"
    ]


def test_a_release_frees_only_the_joints_still_held_when_the_source_opened_one():
    hand, holds = _tendon_holds()
    servo = hand.servo(4)
    q = np.zeros(len(JOINTS))
    q[[IDX, JOINT_INDEX["index_intermediate_x"]]] = 0.5
    positions = _fresh(JointMap(hand).to_ticks(q))
    assert len(update(holds, positions, _fresh({4: 300.0}), q)) == 2
    opened = q.copy()
    opened[IDX] = 0.1  # the source opens the proximal joint: its hold ends, the intermediate's stays
    holds.apply(opened)
    assert list(holds.holds) == ["index_intermediate_x"]
    assert update(holds, positions, _fresh({4: 100.0}), opened) == [
        f"contact released: {servo.describe()} load 100.0 < 150, index_intermediate_x free"
    ]
    assert holds.holds == {}


def test_a_stale_position_with_a_value_is_not_taken_as_measured():
    hand, holds = _holds()
    servo = hand.servo(4)
    jm = JointMap(hand)
    q = np.zeros(len(JOINTS))
    q[IDX] = 0.6
    old = q.copy()
    old[IDX] = 0.2
    positions = {sid: Reading(v, False, None, error="no reply") for sid, v in jm.to_ticks(old).items()}
    update(holds, positions, _fresh({servo.id: servo.load_threshold}), q)
    assert holds.holds["index_proximal_x"].at == 0.6  # the commanded angle: no fresh measurement


def test_a_held_joint_the_source_leaves_unset_does_not_stop_the_other_holds():
    hand, holds = _holds()
    q = np.zeros(len(JOINTS))
    positions = _fresh(JointMap(hand).to_ticks(q))
    update(holds, positions, _fresh({4: 300.0, 8: 300.0}), q)
    q[IDX] = np.nan  # the first hold's joint: not commanded this cycle
    sent = holds.apply(q)
    assert (
        np.isnan(sent[IDX])
        and sent[JOINT_INDEX["middle_proximal_x"]] == holds.holds["middle_proximal_x"].goal
    )
    assert set(holds.holds) == {"index_proximal_x", "middle_proximal_x"}


def test_a_source_exactly_at_the_open_tolerance_still_holds():
    from bridge.holds import OPEN_TOL_RAD

    hand, holds = _holds()
    q = np.zeros(len(JOINTS))
    q[IDX] = 0.6
    update(holds, _fresh(JointMap(hand).to_ticks(q)), _fresh({4: 300.0}), q)
    h = holds.holds["index_proximal_x"]
    q[IDX] = h.at - OPEN_TOL_RAD
    assert holds.apply(q)[IDX] == h.goal and "index_proximal_x" in holds.holds


def test_the_report_rounds_the_held_angle_to_a_microradian():
    hand, holds = _holds()
    q = np.zeros(len(JOINTS))
    q[IDX] = 0.123456789  # commanded below the measured angle: held at the commanded one
    measured = q.copy()
    measured[IDX] = 0.6
    update(holds, _fresh(JointMap(hand).to_ticks(measured)), _fresh({4: 300.0}), q)
    assert holds.holds["index_proximal_x"].at == 0.123456789
    assert holds.report() == {hand.servo(4).describe(): {"index_proximal_x": 0.123457}}
