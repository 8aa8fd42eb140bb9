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
