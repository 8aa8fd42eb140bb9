"""The joint map: the formula and its order, round trips for every shipped hand, and the limits —
including a property test that no target, however wild, puts a goal outside the limits."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridge.errors import SafetyError
from bridge.handfile import load_hand, parse_hand
from bridge.jointmap import JointMap, LimitEvent
from sim.names import JOINT_INDEX, JOINTS

SHIPPED = ("sim25", "mock25", "differential8", "tendon5")
RPT_4096 = 2 * math.pi / 4096

ONE = """\
buses:
  b: {protocol: mock}
speed_limit: 2.0
joints:
  index_proximal_x: [-0.5, 1.5]
  index_proximal_y: [-0.4, 0.4]
unmapped: [palm, thumb, middle, ring, pinky, index_intermediate_x, index_distal_x]
servos:
  - id: 7
    model: xl330-m288
    bus: b
    joints: {index_proximal_x: 1.0}
    offset: 0.1
    calibration: {zero: 2000, direction: -1, min: 500, max: 3500}
  - id: 9
    model: xl330-m288
    bus: b
    joints: {index_proximal_y: 2.0}
    calibration: {zero: 2048, direction: 1, min: 1000, max: 3000}
"""

# A differential pair whose tick limits are narrower than its joint box: the servo clamp must bite.
NARROW_PAIR = """\
buses:
  b: {protocol: feetech-scs, port: /dev/null, baud: 1000000}
joints:
  index_proximal_x: [-0.6, 1.55]
  index_proximal_y: [-0.35, 0.35]
unmapped: [palm, thumb, middle, ring, pinky, index_intermediate_x, index_distal_x]
servos:
  - id: 1
    model: scs0009
    bus: b
    joints: {index_proximal_x: 1.0, index_proximal_y: 1.0}
    offset: 0.05
    calibration: {zero: 512, direction: 1, min: 450, max: 700}
  - id: 2
    model: scs0009
    bus: b
    joints: {index_proximal_x: -1.0, index_proximal_y: 1.0}
    calibration: {zero: 512, direction: -1, min: 300, max: 600}
"""


def q_of(**angles: float) -> np.ndarray:
    q = np.zeros(len(JOINTS))
    for name, v in angles.items():
        q[JOINT_INDEX[name]] = v
    return q


def random_in_limits(jmap: JointMap, rng: np.random.Generator) -> np.ndarray:
    q = np.zeros(len(JOINTS))
    m = jmap.mapped
    q[m] = rng.uniform(jmap.joint_lo[m], jmap.joint_hi[m])
    return q


@pytest.fixture(scope="module")
def one() -> JointMap:
    return JointMap(parse_hand(ONE, "one.yaml"))


# -- the formula and the order of offset, direction and zero -----------------------------------


def test_offset_is_applied_in_servo_space_before_the_direction_then_zero(one):
    q = q_of(index_proximal_x=0.2, index_proximal_y=0.1)
    np.testing.assert_allclose(one.servo_angles(q), [0.2 + 0.1, 2.0 * 0.1])
    # servo 7: direction -1 inverts (ratio·q + offset), then the zero tick is added
    expected7 = 2000 - (0.2 + 0.1) / RPT_4096
    expected9 = 2048 + 0.2 / RPT_4096
    np.testing.assert_allclose(one.ticks_float(q), [expected7, expected9])
    assert one.to_ticks(q) == {7: round(expected7), 9: round(expected9)}
    # the other orders would give different ticks, so the test pins the documented one down
    offset_after_direction = 2000 - 0.2 / RPT_4096 + 0.1 / RPT_4096
    assert abs(one.ticks_float(q)[0] - offset_after_direction) > 100
    # at q = 0 the servo sits at its offset: zero - offset/rad_per_tick for direction -1
    assert one.to_ticks(np.zeros(25))[7] == round(2000 - 0.1 / RPT_4096)


def test_differential_pair_flex_and_spread():
    hand = load_hand("differential8")
    jmap = JointMap(hand)
    flex, spread = 0.8, 0.2
    q = q_of(index_proximal_x=flex, index_proximal_y=spread)
    s1, s2 = jmap.servo_angles(q)[:2]
    a, b = hand.servos[:2]
    assert s1 == pytest.approx(flex + spread + a.offset)
    assert s2 == pytest.approx(-flex + spread + b.offset)
    assert ((s1 - a.offset) - (s2 - b.offset)) / 2 == pytest.approx(flex)
    back = jmap.to_joints(jmap.to_ticks(q))
    rpt = hand.servos[0].model.rad_per_tick
    assert back[JOINT_INDEX["index_proximal_x"]] == pytest.approx(flex, abs=rpt)
    assert back[JOINT_INDEX["index_proximal_y"]] == pytest.approx(spread, abs=rpt)


def test_tendon_one_servo_sums_its_joints():
    hand = load_hand("tendon5")
    jmap = JointMap(hand)
    index = hand.servo(2)
    q = q_of(index_proximal_x=0.5, index_intermediate_x=0.4, index_distal_x=0.3)
    want = 1.2 * 0.5 + 1.0 * 0.4 + 0.8 * 0.3 + index.offset
    assert jmap.servo_angles(q)[1] == pytest.approx(want)
    # inverse: the q closest to the default that gives the same servo angle
    ticks = jmap.to_ticks(q)
    assert jmap.to_ticks(jmap.to_joints(ticks)) == ticks
    near = jmap.to_joints(ticks, default=q)
    np.testing.assert_allclose(near, q, atol=index.model.rad_per_tick)
    # with no default the minimum-norm solution is proportional to the ratios
    mn = jmap.to_joints(ticks)
    row = np.array([1.2, 1.0, 0.8])
    part = mn[[JOINT_INDEX[j] for j in ("index_proximal_x", "index_intermediate_x", "index_distal_x")]]
    np.testing.assert_allclose(part / np.linalg.norm(part), row / np.linalg.norm(row), atol=1e-9)


# -- round trips for every shipped hand --------------------------------------------------------


@pytest.mark.parametrize("name", SHIPPED)
def test_round_trip_ticks_to_joints_to_ticks(name):
    jmap = JointMap(load_hand(name))
    rng = np.random.default_rng(1)
    for _ in range(50):
        ticks = {
            sid: int(rng.integers(jmap.tick_min[i], jmap.tick_max[i] + 1)) for i, sid in enumerate(jmap.ids)
        }
        assert jmap.to_ticks(jmap.to_joints(ticks)) == ticks


@pytest.mark.parametrize("name", SHIPPED)
def test_round_trip_joints_to_ticks_to_joints(name):
    jmap = JointMap(load_hand(name))
    rng = np.random.default_rng(2)
    rpt = float(jmap.rad_per_tick.max())
    for _ in range(50):
        q = random_in_limits(jmap, rng)
        back = jmap.to_joints(jmap.to_ticks(q), default=q)
        np.testing.assert_allclose(back[jmap.mapped], q[jmap.mapped], atol=rpt)
        np.testing.assert_array_equal(back[~jmap.mapped], q[~jmap.mapped])  # unmapped: the default
        # direct and differential hands are square: exact without a default too
        if name != "tendon5":
            np.testing.assert_allclose(
                jmap.to_joints(jmap.to_ticks(q))[jmap.mapped], q[jmap.mapped], atol=rpt
            )


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_calibrations_cover_their_joint_limits(name):
    jmap = JointMap(load_hand(name))
    assert jmap.coverage_problems() == []
    # so any q within the joint limits maps inside the tick limits with no event
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = random_in_limits(jmap, rng)
        goals, events = jmap.clamp(q)
        assert events == []
        assert goals == jmap.to_ticks(q)


def test_to_joints_missing_servo_and_unmapped_joints():
    jmap = JointMap(load_hand("differential8"))
    ticks = jmap.to_ticks(np.zeros(25))
    del ticks[1]  # one servo of the index pair did not answer
    q = jmap.to_joints(ticks)
    assert np.isnan(q[JOINT_INDEX["index_proximal_x"]]) and np.isnan(q[JOINT_INDEX["index_proximal_y"]])
    assert q[JOINT_INDEX["middle_proximal_x"]] == pytest.approx(0, abs=0.01)
    assert np.isnan(q[JOINT_INDEX["thumb_proximal_x"]])  # unmapped, no default
    d = np.full(25, 0.25)
    assert jmap.to_joints(jmap.to_ticks(np.zeros(25)), default=d)[JOINT_INDEX["thumb_proximal_x"]] == 0.25
    with pytest.raises(ValueError, match="shape"):
        jmap.to_joints(ticks, default=np.zeros(3))


def test_coverage_problems_name_the_servo():
    jmap = JointMap(parse_hand(NARROW_PAIR, "pair.yaml"))
    (p1, p2) = jmap.coverage_problems()
    assert p1.startswith("servo 1 (index_proximal_x+index_proximal_y)") and "[450, 700]" in p1
    assert p2.startswith("servo 2")


# -- limits -------------------------------------------------------------------------------------


def test_in_range_target_passes_unchanged(one):
    q = q_of(index_proximal_x=0.3, index_proximal_y=-0.1)
    target = one.to_ticks(q)
    goals, events = one.limit(q, target, dt=0.01)
    assert goals == target and events == []
    assert all(type(v) is int for v in goals.values())


def test_joint_clamp(one):
    q = q_of(index_proximal_x=2.5)
    goals, events = one.clamp(q)
    (ev,) = events
    assert (ev.kind, ev.servo_ids, ev.joints, ev.asked, ev.applied, ev.unit) == (
        "joint",
        (7,),
        ("index_proximal_x",),
        2.5,
        1.5,
        "rad",
    )
    assert goals[7] == one.to_ticks(q_of(index_proximal_x=1.5))[7]
    assert str(ev) == ("servo 7 (index_proximal_x): joint limit: asked 2.5 rad, applied 1.5 rad")


def test_servo_clamp_is_the_final_guard_for_a_coupled_map():
    jmap = JointMap(parse_hand(NARROW_PAIR, "pair.yaml"))
    q = q_of(index_proximal_x=1.5, index_proximal_y=0.3)  # inside the joint limits
    goals, events = jmap.clamp(q)
    assert [e.kind for e in events] == ["servo", "servo"]
    assert goals == {1: 700, 2: 600}  # servo 2: -1.5 + 0.3 = -1.2 rad, inverted: 746 ticks > 600
    assert events[0].servo_ids == (1,) and events[0].joints == ("index_proximal_x", "index_proximal_y")
    assert events[0].asked == pytest.approx(jmap.ticks_float(q)[0]) and events[0].applied == 700


def test_speed_limit(one):
    step = one.max_step(0.01)
    assert step == {7: math.floor(2.0 * 0.01 / RPT_4096), 9: math.floor(2.0 * 0.01 / RPT_4096)}
    prev = one.to_ticks(np.zeros(25))
    q = q_of(index_proximal_x=1.0)
    goals, events = one.limit(q, prev, dt=0.01)
    assert goals[7] == prev[7] - step[7]  # direction -1: closing lowers the ticks
    assert goals[9] == prev[9]
    (ev,) = events
    assert ev.kind == "speed" and ev.servo_ids == (7,) and ev.asked == one.to_ticks(q)[7]
    assert one.max_step(1e-6) == {7: 1, 9: 1}  # at least one tick per cycle


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_target_holds_the_previous_goal(one, bad):
    prev = {7: 1900, 9: 2100}
    q = q_of(index_proximal_x=bad, index_proximal_y=0.01)
    goals, events = one.limit(q, prev, dt=0.01)
    assert goals[7] == 1900
    assert goals[9] == one.limit(q_of(index_proximal_y=0.01), prev, 0.01).goals[9]
    (ev,) = [e for e in events if e.kind == "nonfinite"]
    assert ev.servo_ids == (7,) and ev.joints == ("index_proximal_x",) and ev.applied == 1900
    assert "servo 7" in str(ev) and "index_proximal_x" in str(ev)
    with pytest.raises(SafetyError, match=r"servo 7.*index_proximal_x"):
        one.clamp(q)  # nothing to hold


def test_non_finite_unmapped_joint_is_ignored(one):
    prev = one.to_ticks(np.zeros(25))
    goals, events = one.limit(q_of(palm_tx=math.nan, thumb_proximal_x=math.inf), prev, 0.01)
    assert goals == prev and events == []


def test_nan_in_a_coupled_joint_holds_the_whole_pair():
    jmap = JointMap(load_hand("differential8"))
    prev = jmap.to_ticks(np.zeros(25))
    q = q_of(index_proximal_y=math.nan, middle_proximal_x=0.001)
    goals, events = jmap.limit(q, prev, 0.01)
    assert goals[1] == prev[1] and goals[2] == prev[2]
    assert sorted(e.servo_ids[0] for e in events if e.kind == "nonfinite") == [1, 2]


def test_previous_goal_outside_the_limits_is_clamped_in(one):
    goals, events = one.limit(np.zeros(25), {7: 9000, 9: 2048}, dt=0.01)
    assert 500 <= goals[7] <= 3500 and goals[7] >= 3500 - one.max_step(0.01)[7]
    assert events[0].kind == "previous" and events[0].asked == 9000 and events[0].applied == 3500


def test_bad_calls_are_value_errors(one):
    with pytest.raises(ValueError, match="no previous goal for servo"):
        one.limit(np.zeros(25), {7: 2000}, 0.01)
    with pytest.raises(ValueError, match="dt"):
        one.limit(np.zeros(25), {7: 2000, 9: 2000}, 0.0)
    with pytest.raises(ValueError, match="dt"):
        one.limit(np.zeros(25), {7: 2000, 9: 2000}, math.nan)
    with pytest.raises(ValueError, match="shape"):
        one.limit(np.zeros(24), {7: 2000, 9: 2000}, 0.01)
    with pytest.raises(ValueError, match="integer ticks"):
        one.limit(np.zeros(25), {7: 2000.5, 9: 2000}, 0.01)


# -- the property: no target, however wild, gets past the limits ------------------------------

WILD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10, max_value=10),
    st.sampled_from([0.0, 1e308, -1e308, 1e-300, math.pi, -math.pi]),
)
MAPS = {name: JointMap(load_hand(name)) for name in SHIPPED}
MAPS["narrow_pair"] = JointMap(parse_hand(NARROW_PAIR, "pair.yaml"))
MAPS["one"] = JointMap(parse_hand(ONE, "one.yaml"))


@st.composite
def cases(draw):
    name = draw(st.sampled_from(sorted(MAPS)))
    jmap = MAPS[name]
    q = np.array(draw(st.lists(WILD, min_size=25, max_size=25)))
    inside = draw(st.booleans())
    prev = {}
    for i, sid in enumerate(jmap.ids):
        lo, hi = int(jmap.tick_min[i]), int(jmap.tick_max[i])
        prev[sid] = draw(st.integers(lo, hi) if inside else st.integers(-100000, 100000))
    dt = draw(st.floats(min_value=1e-5, max_value=0.5))
    return jmap, q, prev, dt, inside


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_property_no_goal_outside_the_limits_or_faster_than_the_speed_limit(case):
    jmap, q, prev, dt, inside = case
    goals, events = jmap.limit(q, prev, dt)
    step = jmap.max_step(dt)
    assert set(goals) == set(jmap.ids)
    for i, sid in enumerate(jmap.ids):
        g = goals[sid]
        assert type(g) is int
        lo, hi = int(jmap.tick_min[i]), int(jmap.tick_max[i])
        assert lo <= g <= hi
        start = prev[sid] if inside else min(max(prev[sid], lo), hi)
        assert abs(g - start) <= step[sid]
    assert all(isinstance(e, LimitEvent) for e in events)
    # every change from what was asked is reported, naming the servo
    if np.all(np.isfinite(q)):
        asked = jmap.to_ticks(np.clip(q, -1e6, 1e6))
        for sid in jmap.ids:
            if goals[sid] != asked[sid]:
                assert any(sid in e.servo_ids for e in events)


# -- the start ramp -----------------------------------------------------------------------------


def test_start_ramp_moves_slowly_and_arrives_together():
    jmap = JointMap(load_hand("sim25"))
    present = jmap.to_ticks(np.zeros(25))
    present[4] += 300
    first, _ = jmap.clamp(q_of(index_proximal_x=1.2, middle_intermediate_x=0.9))
    ramp = jmap.start_ramp(present, first, dt=0.01)
    full = jmap.max_step(0.01)
    slow = {sid: max(1, full[sid] // 4) for sid in full}
    assert ramp[0] == present and ramp[-1] == first
    longest = max(math.ceil(abs(first[s] - present[s]) / slow[s]) for s in jmap.ids)
    assert len(ramp) == longest + 1
    for a, b in itertools.pairwise(ramp):
        for i, sid in enumerate(jmap.ids):
            assert abs(b[sid] - a[sid]) <= slow[sid]
            assert jmap.tick_min[i] <= b[sid] <= jmap.tick_max[i]
    # monotonic per servo: a ramp never overshoots
    for sid in jmap.ids:
        seq = [pose[sid] for pose in ramp]
        assert seq == sorted(seq) or seq == sorted(seq, reverse=True)


def test_start_ramp_already_there_is_one_pose():
    jmap = JointMap(load_hand("tendon5"))
    here = jmap.to_ticks(np.zeros(25))
    assert jmap.start_ramp(here, here, dt=0.01) == [here]


def test_start_ramp_present_slightly_outside_is_taken_as_the_limit(one):
    goal = {7: 2000, 9: 2048}
    ramp = one.start_ramp({7: 3510, 9: 2048}, goal, dt=0.01)  # 10 ticks past max, tolerance = one step
    assert ramp[0] == {7: 3500, 9: 2048} and ramp[-1] == goal


def test_start_ramp_refuses_a_present_pose_far_outside(one):
    with pytest.raises(
        SafetyError,
        match=r"servo 7 \(index_proximal_x\): present position 3900 ticks .* \[500, 3500\] by 400",
    ):
        one.start_ramp({7: 3900, 9: 2048}, {7: 2000, 9: 2048}, dt=0.01)
    with pytest.raises(SafetyError, match=r"servo 9.*first goal 3001"):
        one.start_ramp({7: 2000, 9: 2048}, {7: 2000, 9: 3001}, dt=0.01)
    with pytest.raises(SafetyError, match=r"servo 9.*no present position"):
        one.start_ramp({7: 2000}, {7: 2000, 9: 2048}, dt=0.01)
    assert one.start_ramp({7: 3900, 9: 2048}, {7: 2000, 9: 2048}, dt=0.01, tolerance=500)[0][7] == 3500


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_property_start_ramp_stays_within_limits_and_speed(data):
    jmap = MAPS[data.draw(st.sampled_from(sorted(MAPS)))]
    present, goal = {}, {}
    for i, sid in enumerate(jmap.ids):
        lo, hi = int(jmap.tick_min[i]), int(jmap.tick_max[i])
        present[sid] = data.draw(st.integers(lo, hi))
        goal[sid] = data.draw(st.integers(lo, hi))
    dt = data.draw(st.floats(min_value=1e-3, max_value=0.05))
    fraction = data.draw(st.floats(min_value=0.05, max_value=1.0))
    ramp = jmap.start_ramp(present, goal, dt, speed_fraction=fraction)
    step = jmap.max_step(dt)
    assert ramp[0] == present and ramp[-1] == goal
    for a, b in itertools.pairwise(ramp):
        for i, sid in enumerate(jmap.ids):
            assert abs(b[sid] - a[sid]) <= max(1, math.floor(step[sid] * fraction))
            assert jmap.tick_min[i] <= b[sid] <= jmap.tick_max[i]
