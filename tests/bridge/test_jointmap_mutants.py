"""The joint map, pinned down where mutation testing (tools/mutate.py) found its tests loose: the clamp
event's text, the inverse map's defaults, holding a non-finite target, the joint box and the coverage
check at its half-tick margin."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bridge.errors import SafetyError
from bridge.handfile import parse_hand
from bridge.jointmap import JointMap, LimitEvent
from sim.names import JOINT_INDEX, JOINTS

RPT = 2 * math.pi / 4096  # rad per tick of an XL330


def _hand(zero=2048, direction=1, lo=0.0, hi=1.0, tmin=1000, tmax=3000, offset=0.0):
    return parse_hand(
        f"""\
buses:
  b: {{protocol: mock}}
joints:
  index_proximal_x: [{lo}, {hi}]
unmapped: [palm, thumb, middle, ring, pinky, index_proximal_y, index_intermediate_x, index_distal_x]
servos:
  - id: 4
    model: xl330-m288
    bus: b
    joints: {{index_proximal_x: 1.0}}
    offset: {offset}
    calibration: {{zero: {zero}, direction: {direction}, min: {tmin}, max: {tmax}}}
""",
        "h.yaml",
    )


def _q(value: float, joint: str = "index_proximal_x") -> np.ndarray:
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX[joint]] = value
    return q


def test_a_limit_event_reads_as_one_line_naming_servos_joints_and_values():
    one = LimitEvent("joint", (3,), ("index_proximal_x",), 1.75, 1.6, "rad")
    assert str(one) == "servo 3 (index_proximal_x): joint limit: asked 1.75 rad, applied 1.6 rad"
    pair = LimitEvent("servo", (1, 2), ("index_proximal_x", "index_proximal_y"), 812.4, 700.0, "ticks")
    assert str(pair) == (
        "servos 1, 2 (index_proximal_x+index_proximal_y): servo tick limit: "
        "asked 812.4 ticks, applied 700 ticks"
    )


def test_to_joints_returns_floats_from_an_integer_default_and_leaves_the_default_alone():
    jm = JointMap(_hand())
    ticks = {4: 2048 + 100}
    q = jm.to_joints(ticks, default=[0] * len(JOINTS))  # a list of ints
    assert q.dtype == float
    assert q[JOINT_INDEX["index_proximal_x"]] == pytest.approx(100 * RPT)
    default = np.full(len(JOINTS), 0.25)
    before = default.copy()
    q = jm.to_joints(ticks, default=default)
    assert np.array_equal(default, before)  # a copy was filled, not the caller's array
    assert q[JOINT_INDEX["index_proximal_x"]] == pytest.approx(100 * RPT)
    assert q[JOINT_INDEX["thumb_proximal_x"]] == 0.25


def test_clamp_holds_a_non_finite_target_at_the_given_pose():
    jm = JointMap(_hand())
    limited = jm.clamp(_q(math.nan), hold={4: 2222})
    assert limited.goals == {4: 2222}
    assert [(e.kind, e.servo_ids, e.applied) for e in limited.events] == [("nonfinite", (4,), 2222.0)]
    with pytest.raises(SafetyError, match=r"servo 4 .*non-finite target for index_proximal_x"):
        jm.clamp(_q(math.nan))


def test_clamp_reports_a_hold_pose_outside_the_tick_limits():
    jm = JointMap(_hand())
    limited = jm.clamp(_q(math.inf), hold={4: 3100})
    assert limited.goals == {4: 3000}
    assert [(e.kind, e.applied) for e in limited.events] == [("previous", 3000.0), ("nonfinite", 3000.0)]
    assert limited.events[0].asked == 3100.0 and math.isnan(limited.events[1].asked)


@pytest.mark.parametrize("direction", [1, -1])
def test_the_joint_box_in_ticks_is_exact_for_a_direct_servo(direction):
    jm = JointMap(_hand(direction=direction, lo=-0.25, hi=0.5, offset=0.0))
    lo, hi = jm.joint_box_ticks()
    ends = sorted([2048 + direction * -0.25 / RPT, 2048 + direction * 0.5 / RPT])
    assert lo == pytest.approx([ends[0]]) and hi == pytest.approx([ends[1]])


@pytest.mark.parametrize(
    ("direction", "tmin", "tmax", "narrow"),
    [
        # joint lo = 0 maps exactly onto the zero tick 2048: the low end (direction 1) or the high end
        (1, 2048, 3000, False),  # the box starts on the limit: covered
        (1, 2049, 3000, True),  # one tick short: not covered
        (-1, 1000, 2048, False),
        (-1, 1000, 2047, True),
    ],
)
def test_coverage_is_exact_to_the_tick(direction, tmin, tmax, narrow):
    jm = JointMap(_hand(direction=direction, lo=0.0, hi=0.5, tmin=tmin, tmax=tmax))
    problems = jm.coverage_problems()
    assert bool(problems) is narrow, problems
    if narrow:
        assert problems[0].startswith("servo 4 ")


def _two(tmin=1000, tmax=3000):
    """Two direct servos: 4 on index_proximal_x [0, 1], 5 on middle_proximal_x [0, 1]."""
    return parse_hand(
        f"""\
buses:
  b: {{protocol: mock}}
joints:
  index_proximal_x: [0.0, 1.0]
  middle_proximal_x: [0.0, 1.0]
unmapped: [palm, thumb, ring, pinky, index_proximal_y, index_intermediate_x, index_distal_x,
           middle_proximal_y, middle_intermediate_x, middle_distal_x]
servos:
  - id: 4
    model: xl330-m288
    bus: b
    joints: {{index_proximal_x: 1.0}}
    calibration: {{zero: 2048, direction: 1, min: {tmin}, max: {tmax}}}
  - id: 5
    model: xl330-m288
    bus: b
    joints: {{middle_proximal_x: 1.0}}
    calibration: {{zero: 2048, direction: -1, min: {tmin}, max: {tmax}}}
""",
        "two.yaml",
    )


def test_the_coupled_groups_partition_the_servos():
    from bridge.handfile import load_hand

    for name, pairs in (("differential8", 4), ("mock25", 25), ("tendon5", 5)):
        jm = JointMap(load_hand(name))
        rows = sorted(int(r) for g in jm.groups for r in g.rows)
        assert rows == list(range(len(jm.ids))), name
        assert len(jm.groups) == pairs, name


def test_servo_angles_take_a_batch_of_poses():
    jm = JointMap(_two())
    batch = np.stack([_q(0.1), _q(0.2), _q(0.3, "middle_proximal_x")])
    out = jm.servo_angles(batch)
    assert out.shape == (3, 2)
    assert np.allclose(out, [jm.servo_angles(q) for q in batch])
    with pytest.raises(ValueError, match="25 joint angles"):
        jm.servo_angles(np.zeros((3, 24)))


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # inf · 0 in the map
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_to_ticks_refuses_non_finite_targets_pointing_at_limit(bad):
    jm = JointMap(_two())
    with pytest.raises(
        ValueError, match=r"^to_ticks needs q of shape \(25,\) .*; use limit\(\) for targets$"
    ):
        jm.to_ticks(_q(bad))


def test_a_whole_number_float_previous_goal_is_taken_as_ticks():
    jm = JointMap(_two())
    limited = jm.limit(_q(0.0), {4: 2048.0, 5: 2048}, 0.01)
    assert limited.goals == {4: 2048, 5: 2048} and limited.events == []
    assert all(type(v) is int for v in limited.goals.values())


def test_a_previous_goal_on_the_limits_is_not_an_event_and_outside_them_is_one():
    jm = JointMap(_two())
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX["index_proximal_x"]] = -1.0  # asks below the joint limit: tick 2048
    q[JOINT_INDEX["middle_proximal_x"]] = 0.0
    on = jm.limit(q, {4: 1000, 5: 3000}, 0.01)
    assert [e.kind for e in on.events] == ["joint", "speed", "speed"]
    out = jm.limit(q, {4: 999, 5: 3001}, 0.01)
    prev = [e for e in out.events if e.kind == "previous"]
    assert [(e.servo_ids, e.joints, e.asked, e.applied, e.unit) for e in prev] == [
        ((4,), ("index_proximal_x",), 999.0, 1000.0, "ticks"),
        ((5,), ("middle_proximal_x",), 3001.0, 3000.0, "ticks"),
    ]


def test_below_the_joint_limit_the_goal_is_the_limit_even_where_the_ticks_would_allow_more():
    # the tick range (1000..3000) is wider than the joint box: only the joint clamp can catch this
    jm = JointMap(_two())
    limited = jm.clamp(_q(-0.3))
    assert limited.goals[4] == 2048  # joint lo 0.0 -> the zero tick
    assert [(e.kind, e.servo_ids, e.joints, e.asked, e.applied, e.unit) for e in limited.events] == [
        ("joint", (4,), ("index_proximal_x",), -0.3, 0.0, "rad")
    ]
    above = jm.clamp(_q(1.3))
    assert above.goals[4] == 2048 + round(1.0 / RPT)
    assert [(e.kind, e.asked, e.applied) for e in above.events] == [("joint", 1.3, 1.0)]


def test_a_target_exactly_on_a_joint_limit_is_not_an_event():
    jm = JointMap(_two())
    assert jm.clamp(_q(1.0)).events == [] and jm.clamp(_q(0.0)).events == []


def test_a_servo_tick_clamp_names_its_joint_in_ticks():
    jm = JointMap(_two(tmin=1900, tmax=2200))
    limited = jm.clamp(_q(1.0))
    assert limited.goals[4] == 2200
    servo = [e for e in limited.events if e.kind == "servo"]
    assert [(e.servo_ids, e.joints, e.applied, e.unit) for e in servo] == [
        ((4,), ("index_proximal_x",), 2200.0, "ticks")
    ]
    assert servo[0].asked == pytest.approx(2048 + 1.0 / RPT)
    # servo 5 turns the other way: its joint's top end is below its min tick
    low = jm.clamp(_q(1.0, "middle_proximal_x"))
    assert low.goals[5] == 1900
    assert [(e.kind, e.servo_ids, e.applied) for e in low.events] == [("servo", (5,), 1900.0)]
    assert low.events[0].asked == pytest.approx(2048 - 1.0 / RPT)


def test_each_non_finite_event_names_only_its_own_servos_joints():
    jm = JointMap(_two())
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX["index_proximal_x"]] = math.nan
    q[JOINT_INDEX["middle_proximal_x"]] = -math.inf
    limited = jm.limit(q, {4: 2100, 5: 2000}, 0.01)
    assert limited.goals == {4: 2100, 5: 2000}
    assert [(e.kind, e.servo_ids, e.joints, e.applied, e.unit) for e in limited.events] == [
        ("nonfinite", (4,), ("index_proximal_x",), 2100.0, "ticks"),
        ("nonfinite", (5,), ("middle_proximal_x",), 2000.0, "ticks"),
    ]


def test_a_speed_event_names_the_joint_the_target_and_the_goal_in_ticks():
    jm = JointMap(_two())
    limited = jm.limit(_q(1.0), {4: 2048, 5: 2048}, 0.01)
    step = jm.max_step(0.01)[4]
    assert limited.goals[4] == 2048 + step
    assert [(e.kind, e.servo_ids, e.joints, e.asked, e.applied, e.unit) for e in limited.events] == [
        ("speed", (4,), ("index_proximal_x",), float(2048 + round(1.0 / RPT)), float(2048 + step), "ticks")
    ]


@pytest.mark.parametrize("fraction", [0.0, -0.1, 1.0001, 1.5, 2.0, math.nan, math.inf])
def test_start_ramp_refuses_a_speed_fraction_outside_zero_to_one(fraction):
    jm = JointMap(_two())
    with pytest.raises(ValueError, match=r"speed_fraction must be in \(0, 1\]"):
        jm.start_ramp({4: 2048, 5: 2048}, {4: 2100, 5: 2048}, 0.01, speed_fraction=fraction)


def test_start_ramp_at_full_speed_moves_a_whole_step_per_cycle():
    jm = JointMap(_two())
    step = jm.max_step(0.01)[4]
    ramp = jm.start_ramp({4: 2048, 5: 2048}, {4: 2048 + 3 * step, 5: 2048}, 0.01, speed_fraction=1)
    assert [g[4] for g in ramp] == [2048 + k * step for k in range(4)]


def test_start_ramp_tolerance_per_servo_and_as_one_number():
    jm = JointMap(_two())
    goal = {4: 1500, 5: 1500}
    # servo 4 is 5 ticks below its min, servo 5 is 5 ticks above its max
    present = {4: 995, 5: 3005}
    ramp = jm.start_ramp(present, goal, 0.01, tolerance={4: 5, 5: 5})
    assert ramp[0] == {4: 1000, 5: 3000}  # taken as the nearest limit
    assert jm.start_ramp(present, goal, 0.01, tolerance=5)[0] == {4: 1000, 5: 3000}
    with pytest.raises(SafetyError) as err:
        jm.start_ramp(present, goal, 0.01, tolerance={4: 5})  # none given for 5: no tolerance
    assert "servo 5 " in str(err.value) and "servo 4 " not in str(err.value)
    assert "by 5 ticks (tolerance 0)" in str(err.value)
    with pytest.raises(SafetyError) as err:
        jm.start_ramp(present, goal, 0.01, tolerance=4)
    msg = str(err.value)
    assert msg.startswith("cannot start: servo 4 ")
    assert (
        "present position 995 ticks is outside its tick limits [1000, 3000] by 5 ticks (tolerance 4)" in msg
    )
    assert "present position 3005 ticks is outside its tick limits [1000, 3000] by 5 ticks" in msg
    assert "; servo 5 " in msg and msg.endswith("move it into range or recalibrate")


def test_start_ramp_reports_every_servo_that_cannot_start_at_once():
    jm = JointMap(_two())
    with pytest.raises(SafetyError) as err:  # a problem on the first servo does not hide the second's
        jm.start_ramp({4: 2048.5}, {4: 2048, 5: 2048}, 0.01)
    assert "servo 4 " in str(err.value) and "servo 5 (middle_proximal_x): no present position" in str(
        err.value
    )
    with pytest.raises(SafetyError) as err:
        jm.start_ramp({4: 2048, 5: 2048}, {4: 4000, 5: 4000}, 0.01)
    assert str(err.value).count("is outside its tick limits") == 2
    with pytest.raises(SafetyError) as err:
        jm.start_ramp({5: 2048.5}, {4: 2048, 5: 2048}, 0.01)
    msg = str(err.value)
    assert "servo 4 (index_proximal_x): no present position" in msg
    assert "servo 5 (middle_proximal_x): present position 2048.5 is not an integer tick" in msg
    with pytest.raises(SafetyError) as err:
        jm.start_ramp({4: 2048, 5: 2048}, {5: 4000}, 0.01)
    msg = str(err.value)
    assert "servo 4 (index_proximal_x): no first goal" in msg
    assert "servo 5 (middle_proximal_x): first goal 4000 is outside its tick limits [1000, 3000]" in msg


def test_max_step_is_the_whole_number_of_ticks_the_speed_limit_allows():
    jm = JointMap(_two())
    dt = 13 * jm.rad_per_tick[0] / jm.speed[0]  # exactly 13 ticks per cycle, up to rounding
    assert jm.max_step(dt) == {4: 13, 5: 13}
    assert jm.max_step(1e-6) == {4: 1, 5: 1}  # never less than one tick


@pytest.mark.parametrize("present", [True, "2048", 2048.5, math.nan])
def test_start_ramp_refuses_a_present_position_that_is_not_a_tick(present):
    jm = JointMap(_two())
    with pytest.raises(SafetyError, match="is not an integer tick"):
        jm.start_ramp({4: present, 5: 2048}, {4: 2048, 5: 2048}, 0.01)


@pytest.mark.parametrize("present", [2048.0, np.float64(2048.0), np.int32(2048)])
def test_start_ramp_takes_a_whole_number_present_position(present):
    jm = JointMap(_two())
    assert jm.start_ramp({4: present, 5: 2048}, {4: 2048, 5: 2048}, 0.01) == [{4: 2048, 5: 2048}]


def test_index_maps_servo_ids_to_rows_and_messages_list_every_servo_and_joint():
    from bridge.handfile import load_hand

    jm = JointMap(_two())
    assert jm.index == {4: 0, 5: 1}
    with pytest.raises(ValueError, match=r"^no previous goal for servo\(s\) 4, 5$"):
        jm.limit(_q(0.0), {}, 0.01)
    pair = JointMap(load_hand("differential8"))
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX["index_proximal_x"]] = q[JOINT_INDEX["index_proximal_y"]] = math.nan
    with pytest.raises(
        SafetyError, match="non-finite target for index_proximal_x, index_proximal_y and no goal"
    ):
        pair.clamp(q)


# -- the inverse map at once (to_joints_array), from the joint map's second mutation run -----------

IPX, MPX = JOINT_INDEX["index_proximal_x"], JOINT_INDEX["middle_proximal_x"]


def test_ticks_to_angles_undoes_angles_to_ticks_whatever_the_direction_and_zero():
    jm = JointMap(_two())  # servo 5 turns the other way
    angles = np.array([0.3, -0.7])
    ticks = jm.angles_to_ticks(angles)
    assert_close = np.testing.assert_allclose
    assert_close(ticks, [2048 + 0.3 / RPT, 2048 + 0.7 / RPT], rtol=1e-12)
    assert_close(jm.ticks_to_angles(ticks), angles, rtol=1e-12)
    assert_close(jm.ticks_to_angles(np.array([2048 + 100, 2048 + 100])), [100 * RPT, -100 * RPT], rtol=1e-12)


def test_a_default_with_unknown_joints_still_solves_the_mapped_ones():
    jm = JointMap(_two())
    default = np.full(len(JOINTS), np.nan)
    default[IPX], default[MPX] = 0.1, 0.1
    q = jm.to_joints_array(np.array([2048 + 0.5 / RPT, 2048 - 0.25 / RPT]), default)
    assert q[IPX] == pytest.approx(0.5, abs=1e-12) and q[MPX] == pytest.approx(0.25, abs=1e-12)
    unmapped = np.ones(len(JOINTS), dtype=bool)
    unmapped[[IPX, MPX]] = False
    assert np.isnan(q[unmapped]).all()  # the default's own unknowns stay unknown


def test_a_servo_without_a_value_leaves_its_joints_unknown_and_the_others_solved_exactly():
    jm = JointMap(_two())
    default = np.full(len(JOINTS), 0.1)
    q = jm.to_joints_array(np.array([2048 + 0.5 / RPT, np.nan]), default)
    assert q[IPX] == pytest.approx(0.5, abs=1e-12)  # from its ticks, not the default
    assert np.isnan(q[MPX])
    rest = np.ones(len(JOINTS), dtype=bool)
    rest[[IPX, MPX]] = False
    assert (q[rest] == 0.1).all()


def test_whole_number_float_previous_goals_exactly_on_the_tick_limits_are_no_event():
    jm = JointMap(_two())
    q = np.zeros(len(JOINTS))
    q[IPX] = -1.0  # below the joint limit: tick 2048
    on = jm.limit(q, {4: 1000.0, 5: np.int64(3000)}, 0.01)  # the careful path: not plain ints
    assert [e.kind for e in on.events] == ["joint", "speed", "speed"]


def test_previous_goals_as_an_array_are_checked_as_the_mapping_is():
    from bridge.handfile import load_hand

    jm = JointMap(load_hand("mock25"))
    n = len(jm.ids)
    q = np.zeros(len(JOINTS))
    inside = jm.to_ticks(q)
    as_array = np.array([inside[sid] for sid in jm.ids], dtype=np.int64)
    assert jm.limit(q, as_array, 0.01) == jm.limit(q, inside, 0.01)
    # out of the tick limits: clamped and reported, as the mapping's are
    low = {sid: int(jm.tick_min[i]) - 5 for i, sid in enumerate(jm.ids)}
    from_array = jm.limit(q, np.array(list(low.values()), dtype=np.int64), 0.01)
    assert from_array == jm.limit(q, low, 0.01) and from_array.events
    high = np.array([int(t) + 5 for t in jm.tick_max], dtype=np.int64)
    assert jm.limit(q, high, 0.01) == jm.limit(q, dict(zip(jm.ids, high.tolist(), strict=True)), 0.01)
    # floats: whole ones accepted, others refused naming the servo, as the mapping's are
    assert jm.limit(q, as_array.astype(float), 0.01) == jm.limit(q, inside, 0.01)
    halves = as_array.astype(float)
    halves[3] += 0.5
    with pytest.raises(
        ValueError, match=rf"previous goal of .*servo {jm.ids[3]}\b.* must be integer ticks, got"
    ):
        jm.limit(q, halves, 0.01)
    with pytest.raises(ValueError, match=rf"^previous goals must have shape \({n},\), got \({n - 1},\)$"):
        jm.limit(q, as_array[:-1], 0.01)


def _pair(index: float, middle: float) -> np.ndarray:
    q = _q(index)
    q[JOINT_INDEX["middle_proximal_x"]] = middle
    return q


@pytest.mark.parametrize(("index", "middle"), [(0.9, 0.3), (1.3, 0.3), (0.3, -0.4), (0.3, 1.2)])
def test_a_non_finite_target_changes_nothing_for_the_other_servos(index, middle):
    """Servo 4 (index) and 5 (middle), ticks limited to 1000..2500: a NaN on one joint holds its
    servo; the other's goal and events (joint clamp, tick clamp) are those of the finite target."""
    jm = JointMap(_two(tmax=2500))
    hold = {4: 2048, 5: 2048}
    finite = jm.clamp(_pair(index, middle), hold)
    assert finite.events  # every case clamps something
    for sid, q in ((5, _pair(index, math.nan)), (4, _pair(math.nan, middle))):
        kept = 4 if sid == 5 else 5
        got = jm.clamp(q, hold)
        assert got.goals == {kept: finite.goals[kept], sid: 2048}
        assert [e for e in got.events if e.kind != "nonfinite"] == [
            e for e in finite.events if e.servo_ids == (kept,)
        ]
        (nan_event,) = [e for e in got.events if e.kind == "nonfinite"]
        assert (nan_event.servo_ids, nan_event.applied, nan_event.unit) == ((sid,), 2048.0, "ticks")


def test_a_joint_over_its_limit_names_only_the_servos_that_keep_their_target():
    from bridge.handfile import load_hand

    jm = JointMap(load_hand("differential8"))
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX["index_proximal_x"]] = math.nan  # the index pair holds
    q[JOINT_INDEX["index_proximal_y"]] = 5.0  # over its limit, but only the holding pair uses it
    q[JOINT_INDEX["middle_proximal_y"]] = 5.0
    limited = jm.clamp(q, jm.to_ticks(np.zeros(len(JOINTS))))
    middle = tuple(sorted(s.id for s in jm.hand.servos_of_joint("middle_proximal_y")))
    index = tuple(sorted(s.id for s in jm.hand.servos_of_joint("index_proximal_y")))
    joint = [e for e in limited.events if e.kind == "joint"]
    assert [(tuple(sorted(e.servo_ids)), e.joints) for e in joint] == [(middle, ("middle_proximal_y",))]
    assert sorted(s for e in limited.events if e.kind == "nonfinite" for s in e.servo_ids) == list(index)


@pytest.mark.parametrize("edge", [0.0, 1.0])
def test_a_target_on_a_joint_limit_beside_a_non_finite_one_is_no_event(edge):
    jm = JointMap(_two())
    got = jm.clamp(_pair(edge, math.nan), {4: 2048, 5: 2048})
    assert [e.kind for e in got.events] == ["nonfinite"]
    assert got.goals[4] == jm.clamp(_pair(edge, 0.5)).goals[4]
