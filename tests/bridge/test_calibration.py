"""Calibration math: wrap-aware range recording (both ways across the seam), the calibration it gives,
checks against the joint map, and editing the numbers in hand-file text."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge.calibration import (
    calibrate_servo,
    centering_shift,
    check_range,
    direction_from_motion,
    encoder_modulus,
    record_range,
    set_calibration_in_text,
    unwrap_ticks,
)
from bridge.errors import HandFileError, SafetyError
from bridge.handfile import Calibration, load_hand, parse_hand
from bridge.jointmap import JointMap
from bridge.servo_models import MODELS

XL330, STS, SCS, AX = MODELS["xl330-m288"], MODELS["sts3215"], MODELS["scs0009"], MODELS["ax-12a"]


def readings(raw, shift, modulus=4096):
    return [(r + shift) % modulus for r in raw]


def test_encoder_modulus():
    assert encoder_modulus(XL330) == 4096 and encoder_modulus(STS) == 4096
    assert encoder_modulus(SCS) is None and encoder_modulus(AX) is None


def test_unwrap_crossing_the_seam_upwards_and_downwards():
    up = unwrap_ticks([4080, 4094, 3, 20, 4090], 4096)
    assert up.tolist() == [4080, 4094, 4099, 4116, 4090]
    down = unwrap_ticks([10, 1, 4093, 4000, 15], 4096)
    assert down.tolist() == [10, 1, -3, -96, 15]
    assert unwrap_ticks([1000, 10, 1020], None).tolist() == [1000, 10, 1020]  # no seam on a 300° servo
    with pytest.raises(ValueError, match=r"0\.\.4095"):
        unwrap_ticks([5000], 4096)
    with pytest.raises(ValueError, match="integers"):
        unwrap_ticks([1.5], 4096)
    with pytest.raises(ValueError, match="non-empty"):
        unwrap_ticks([], 4096)


@pytest.mark.parametrize(
    ("samples", "lo", "hi"),
    [
        ([3900, 4050, 4095, 0, 300, 500, 200], 3900, 4596),  # up across the seam
        ([300, 100, 0, 4095, 3800, 3700, 4000], -396, 300),  # down across the seam
    ],
)
def test_range_across_the_seam_becomes_a_centred_calibration(samples, lo, hi):
    rec = record_range(samples, XL330)
    assert (rec.lo, rec.hi, rec.crossed_seam, rec.first) == (lo, hi, True, samples[0])
    res = calibrate_servo(rec, XL330, margin=10)
    cal = res.calibration
    assert 0 <= cal.min < cal.max <= 4095
    assert cal.max - cal.min == (hi - lo) - 20
    assert abs((cal.min + cal.max) / 2 - XL330.center_tick) <= 1
    # consistency: every sample, read with the shift, lies inside [min - margin, max + margin]
    for r in readings(samples, res.shift):
        assert cal.min - 10 <= r <= cal.max + 10
    assert cal.zero == (cal.min + cal.max + 1) // 2


def test_range_that_fits_needs_no_shift():
    rec = record_range([1500, 1800, 2600, 2200], XL330)
    assert not rec.crossed_seam
    res = calibrate_servo(rec, XL330)
    assert res.shift == 0 and (res.calibration.min, res.calibration.max) == (1500, 2600)
    assert res.as_dict() == {"zero": 2050, "direction": 1, "min": 1500, "max": 2600}
    centred = calibrate_servo(rec, XL330, center=True)
    assert centred.shift == 2048 - 2050 and centred.calibration.min == 1498


def test_300_degree_servo_records_raw_ticks():
    rec = record_range([512, 100, 900, 512], SCS)
    assert (rec.lo, rec.hi, rec.crossed_seam, rec.modulus) == (100, 900, False, None)
    res = calibrate_servo(rec, SCS, center=True)
    assert res.shift == 0 and (res.calibration.min, res.calibration.max) == (100, 900)


def test_zero_pose_with_offset_and_direction():
    # the user starts at the zero pose (sample 0), crosses the seam going down, comes back
    samples = [50, 10, 4090, 3500, 3000, 3600, 200, 400]
    rec = record_range(samples, XL330)
    offset = 0.1  # rad: servo angle at the zero pose
    res = calibrate_servo(rec, XL330, zero=rec.first, direction=-1, offset=offset)
    zero_pose_reading = (samples[0] + res.shift) % 4096
    want = round(zero_pose_reading + offset / XL330.rad_per_tick)  # direction -1: zero = t + offset/rpt
    assert res.calibration.zero == want
    assert res.calibration.direction == -1
    # round trip: at the zero pose (servo angle = offset) the map gives back the zero-pose reading
    assert round(res.calibration.zero - offset / XL330.rad_per_tick) == zero_pose_reading


def test_errors():
    with pytest.raises(SafetyError, match="wider"):
        centering_shift(record_range([*range(0, 4096, 100), 0, 100], XL330), XL330)
    rec = record_range([1000, 2000], XL330)
    with pytest.raises(SafetyError, match="margin"):
        calibrate_servo(rec, XL330, margin=600)
    with pytest.raises(ValueError, match="direction"):
        calibrate_servo(rec, XL330, direction=0)
    with pytest.raises(SafetyError, match="zero tick"):
        calibrate_servo(rec, XL330, zero=1000, offset=-5.0)
    assert direction_from_motion(2048, 2300) == 1 and direction_from_motion(2048, 1900) == -1
    with pytest.raises(SafetyError, match="did not move"):
        direction_from_motion(2048, 2048)


def test_sts_shift_fits_its_homing_offset_register():
    # a range centred on the seam needs a half-turn shift; STS homing offset holds only ±2047
    rec = record_range([4000, 4095, 0, 96], STS)
    shift = centering_shift(rec, STS)
    assert abs(shift) <= 2047
    res = calibrate_servo(rec, STS)
    for r in readings([4000, 4095, 0, 96], res.shift):
        assert res.calibration.min <= r <= res.calibration.max


@st.composite
def sweeps(draw):
    start = draw(st.integers(0, 4095))
    steps = draw(st.lists(st.integers(-300, 300), min_size=1, max_size=60))
    walk = np.cumsum([0, *steps])
    if walk.max() - walk.min() > 4000:
        walk = walk * 4000 // max(1, walk.max() - walk.min())
    return [int((start + w) % 4096) for w in walk], draw(st.sampled_from([XL330, STS]))


@settings(max_examples=300, deadline=None)
@given(sweeps())
def test_property_every_sample_lies_in_the_recorded_range_after_the_shift(case):
    samples, model = case
    rec = record_range(samples, model)
    res = calibrate_servo(rec, model)
    cal = res.calibration
    assert 0 <= cal.min <= cal.max <= 4095
    assert cal.max - cal.min == rec.span
    assert [(r + res.shift) % 4096 for r in samples] == [
        int(u) + (cal.min - rec.lo) for u in unwrap_ticks(samples, 4096)
    ]
    if rec.crossed_seam:
        assert abs((cal.min + cal.max) / 2 - model.center_tick) <= 1.5


# -- checks against the joint map --------------------------------------------------------------


def test_check_range_against_the_joint_map():
    hand = load_hand("sim25")
    jmap = JointMap(hand)
    s = hand.servo(4)  # index_proximal_x, direction 1, joint limits [-0.3, 1.6]
    assert check_range(jmap, 4, s.calibration.min, s.calibration.max).ok
    need = check_range(jmap, 4, 0, 4095).needed
    assert need == pytest.approx((2048 - 0.3 / XL330.rad_per_tick, 2048 + 1.6 / XL330.rad_per_tick))
    bad = check_range(jmap, 4, 2000, 2800)
    assert not bad.ok and len(bad.problems) == 2
    assert bad.problems[0].startswith(
        "servo 4 (index_mcp_flex: index_proximal_x): joint limits need 1852 ticks"
    )
    assert "above the range's high end 2800" in bad.problems[1]
    # a freshly recorded calibration (inverted) replaces the file's for the check
    new = Calibration(zero=2048, direction=-1, min=900, max=2300)
    assert check_range(jmap, 4, 900, 2300, calibration=new).ok


def test_check_range_on_a_coupled_servo():
    jmap = JointMap(load_hand("differential8"))
    spec = jmap.hand.servo(1)
    chk = check_range(jmap, 1, spec.calibration.min, spec.calibration.max)
    assert chk.ok
    lo, hi = chk.needed
    # flex + spread over [-0.6, 1.55] × [-0.35, 0.35], plus the offset
    rpt = SCS.rad_per_tick
    assert lo == pytest.approx(512 + (-0.95 + spec.offset) / rpt)
    assert hi == pytest.approx(512 + (1.9 + spec.offset) / rpt)


# -- editing the numbers in place ----------------------------------------------------------------


def test_set_calibration_in_text_keeps_comments_and_other_servos():
    hand = load_hand("sim25")
    new = set_calibration_in_text(hand.text, 5, {"zero": 2100, "min": 1700, "max": 2400, "direction": 1})
    assert [ln for ln in new.splitlines() if ln.lstrip().startswith("#")] == [
        ln for ln in hand.text.splitlines() if ln.lstrip().startswith("#")
    ]
    assert len(new.splitlines()) == len(hand.text.splitlines())
    edited = parse_hand(new, "edited.yaml")
    assert edited.servo(5).calibration == Calibration(2100, 1, 1700, 2400)
    for s_old, s_new in zip(hand.servos, edited.servos, strict=True):
        if s_old.id != 5:
            assert s_old.calibration == s_new.calibration


def test_set_calibration_in_text_block_style_and_errors():
    text = "servos:\n  - id: 3\n    calibration:\n      zero: 10   # centre\n      min: 0\n"
    out = set_calibration_in_text(text, 3, {"zero": 512})
    assert out == "servos:\n  - id: 3\n    calibration:\n      zero: 512   # centre\n      min: 0\n"
    with pytest.raises(HandFileError, match="servo 4"):
        set_calibration_in_text(text, 4, {"zero": 1})
    with pytest.raises(HandFileError, match="no 'max'"):
        set_calibration_in_text(text, 3, {"max": 1})
    with pytest.raises(HandFileError, match="unknown calibration key"):
        set_calibration_in_text(text, 3, {"centre": 1})
