"""Extra servos: a servo that ``follow``s a joint with its own ratio (outside the coupling rule), or
``hold``s a fixed angle. They are validated, limited like every servo, left out of the inverse map,
and torqued, logged and turned off by the drive like every other."""

from __future__ import annotations

import numpy as np
import pytest

from bridge.buses.mock import ManualClock
from bridge.drive import DriveConfig, Driver, bus_for
from bridge.drivelog import DriveLogWriter, Targets
from bridge.errors import HandFileError
from bridge.handfile import parse_hand
from bridge.jointmap import JointMap
from bridge.sources import ReplaySource
from sim.infra.csvlog import read_csv_log
from sim.names import JOINT_INDEX, JOINTS

HAND = """\
name: extra
buses:
  main: {protocol: mock}
joints:
  index_proximal_x: [-0.3, 1.6]
unmapped: [palm, thumb, middle, ring, pinky, index_proximal_y, index_intermediate_x, index_distal_x]
servos:
  - id: 1
    model: xl330-m288
    bus: main
    name: index_mcp
    joints: {index_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1500, max: 3300}
  - id: 2
    model: xl330-m288
    bus: main
    name: index_copy
    follow: {index_proximal_x: 0.5}
    calibration: {zero: 2048, direction: -1, min: 1000, max: 3000}
  - id: 3
    model: xl330-m288
    bus: main
    name: wrist_lock
    hold: 0.2
    calibration: {zero: 2048, direction: 1, min: 1000, max: 3000}
"""
RAD = 2 * np.pi / 4096


def _q(value: float) -> np.ndarray:
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX["index_proximal_x"]] = value
    return q


def test_a_follower_may_share_a_joint_outside_the_coupling_rule():
    # rows [1] and [0.5] over one joint are linearly dependent: as two joints: servos they are refused
    refused = HAND.replace("follow: {index_proximal_x: 0.5}", "joints: {index_proximal_x: 0.5}")
    with pytest.raises(HandFileError, match="linearly dependent"):
        parse_hand(refused, "hand.yaml")
    hand = parse_hand(HAND, "hand.yaml")
    roles = {s.id: s.role for s in hand.servos}
    assert roles == {1: "joints", 2: "follow", 3: "hold"}
    assert [s.id for s in hand.extra_servos] == [2, 3]
    assert hand.servo(2).describe() == "servo 2 (index_copy: follows index_proximal_x)"
    assert hand.servo(3).describe() == "servo 3 (wrist_lock: holds 0.2 rad)"


def test_the_map_drives_a_follower_with_its_ratio_and_keeps_a_hold_fixed():
    jm = JointMap(parse_hand(HAND, "hand.yaml"))
    for value in (0.0, 0.4, 1.2):
        ticks = jm.to_ticks(_q(value))
        assert ticks[1] == round(2048 + value / RAD)
        assert ticks[2] == round(2048 - 0.5 * value / RAD)  # direction -1
        assert ticks[3] == round(2048 + 0.2 / RAD)


def test_the_inverse_reads_joints_from_the_driving_servos_only():
    jm = JointMap(parse_hand(HAND, "hand.yaml"))
    ticks = jm.to_ticks(_q(0.8))
    ticks[2] = 0  # a follower far from its row must not move the answer
    ticks[3] = 4095
    q = jm.to_joints(ticks)
    assert q[JOINT_INDEX["index_proximal_x"]] == pytest.approx(0.8, abs=RAD)
    # without the driver the joint is unknown, whatever the follower says
    del ticks[1]
    assert np.isnan(jm.to_joints(ticks)[JOINT_INDEX["index_proximal_x"]])


def test_joint_limits_clamp_a_follower_too():
    jm = JointMap(parse_hand(HAND, "hand.yaml"))
    limited = jm.clamp(_q(3.0))  # above the joint's 1.6 rad
    assert limited.goals[2] == round(2048 - 0.5 * 1.6 / RAD)
    joint_events = [e for e in limited.events if e.kind == "joint"]
    assert joint_events and 2 in joint_events[0].servo_ids
    # and its own tick range is the last clamp
    narrow = parse_hand(HAND.replace("min: 1000, max: 3000}\n  - id: 3", "min: 1900, max: 3000}\n  - id: 3"))
    goals = JointMap(narrow).clamp(_q(1.6)).goals
    assert goals[2] == 1900


@pytest.mark.parametrize(
    ("old", "new", "field", "fragment"),
    [
        (
            "follow: {index_proximal_x: 0.5}",
            "follow: {index_proximal_y: 0.5}",
            "servos.1.follow.index_proximal_y",
            "which no servo drives",
        ),
        (
            "follow: {index_proximal_x: 0.5}",
            "follow: {index_proximal_x: 0.5}\n    joints: {index_proximal_x: 1.0}",
            "servos.1.follow",
            "one of joints, follow, hold",
        ),
        ("hold: 0.2", "hold: 4.0", "servos.2.hold", "outside [-π, π]"),
        ("hold: 0.2", "hold: high", "servos.2.hold", "must be a number"),
    ],
)
def test_bad_extra_servos_are_named_with_their_line(old, new, field, fragment):
    text = HAND.replace(old, new)
    with pytest.raises(HandFileError) as info:
        parse_hand(text, "hand.yaml")
    lines = str(info.value).splitlines()
    assert any(
        f": {field}:" in line and fragment in line and line.startswith("hand.yaml:") for line in lines
    ), lines


def test_a_servo_with_no_row_at_all_is_refused():
    text = HAND.replace("    hold: 0.2\n", "")
    with pytest.raises(HandFileError, match="missing required key 'joints'"):
        parse_hand(text, "hand.yaml")


def test_the_drive_torques_limits_logs_and_turns_off_extra_servos(tmp_path):
    hand = parse_hand(HAND, "hand.yaml")
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    bus = buses["main"]
    n = 80
    q = np.zeros((n, len(JOINTS)))
    q[:, JOINT_INDEX["index_proximal_x"]] = np.linspace(0.0, 2.5, n)  # past the 1.6 rad limit
    source = ReplaySource(Targets("<test>", np.arange(n) * 0.01, q, ["close"] * n, list(JOINTS)), 0.01)
    log = DriveLogWriter(tmp_path / "drive.csv", hand.ids, {"test": True})
    driver = Driver(hand, buses, source, config=DriveConfig(), log=log, clock=clock, sleep=clock.advance)
    torque_seen: dict[int, bool] = {}
    original = bus.set_torque

    def spy(ids, on):
        for sid in ids:
            torque_seen[sid] = torque_seen.get(sid, False) or on
        return original(ids, on)

    bus.set_torque = spy
    result = driver.run()
    log.close()
    assert result.stopped_by == "end"
    assert torque_seen == {1: True, 2: True, 3: True}
    assert not any(s.torque for s in bus.mock_servos.values())  # all off at the end
    goals = [w.values for w in bus.writes if w.register == "goal_position"]
    assert all(set(g) == {1, 2, 3} for g in goals)
    assert all(1000 <= g[2] <= 3000 and 1000 <= g[3] <= 3000 for g in goals)
    assert goals[-1][2] == round(2048 - 0.5 * 1.6 / RAD)  # clamped by the joint limit
    assert goals[-1][3] == round(2048 + 0.2 / RAD)
    rows = read_csv_log(tmp_path / "drive.csv")
    assert {"goal.2", "pos.2", "ok.2", "goal.3", "pos.3", "ok.3"} <= set(rows.columns)
    assert set(rows.column("ok.2")) == {"1"}
