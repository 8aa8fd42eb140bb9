"""Calibration math, pinned down where mutation testing (tools/mutate.py) found its tests loose: the
exact messages, int64 ticks out of the unwrapping, the ends of every range check (the 0 and 4095 ticks,
a span of exactly one tick range, the half-tick margin of check_range), the homing-offset clamp, models
whose tick range does not start at 0, and editing several numbers of different widths in hand-file text.
"""

from __future__ import annotations

import math
from dataclasses import replace
from types import MappingProxyType

import numpy as np
import pytest

from bridge.calibration import (
    RecordedRange,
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
from bridge.handfile import Calibration, parse_hand
from bridge.jointmap import JointMap
from bridge.servo_models import MODELS

XL330, STS, SCS = MODELS["xl330-m288"], MODELS["sts3215"], MODELS["scs0009"]
RPT = 2 * math.pi / 4096  # rad per tick of an XL330
# A wrapping encoder read as a signed turn, -2048..2047 (the module's formulas hold for any tick range)
SIGNED = replace(XL330, name="signed", tick_range=(-2048, 2047))


def _hand(ratio=1.0, lo=0.0, hi=0.5, zero=2048, direction=1, offset=0.0):
    return parse_hand(
        f"""\
buses:
  b: {{protocol: mock}}
joints:
  index_proximal_x: [{lo!r}, {hi!r}]
unmapped: [palm, thumb, middle, ring, pinky, index_proximal_y, index_intermediate_x, index_distal_x]
servos:
  - id: 4
    model: xl330-m288
    bus: b
    joints: {{index_proximal_x: {ratio}}}
    offset: {offset}
    calibration: {{zero: {zero}, direction: {direction}, min: 0, max: 4095}}
""",
        "h.yaml",
    )


def _rec(lo, hi, modulus=None, crossed_seam=False):
    return RecordedRange(lo, hi, lo, hi, modulus, crossed_seam)


# -- unwrapping and recording ---------------------------------------------------------------------


def test_unwrap_errors_say_exactly_what_is_wrong():
    with pytest.raises(ValueError, match=r"^need a non-empty 1-D sequence of tick samples$"):
        unwrap_ticks([], 4096)
    with pytest.raises(ValueError, match=r"^tick samples must be integers$"):
        unwrap_ticks([1.5], 4096)


def test_unwrap_refuses_a_negative_or_one_past_the_turn_sample_on_a_wrapping_encoder():
    with pytest.raises(ValueError, match=r"^tick samples must be in 0\.\.4095 on a wrapping encoder$"):
        unwrap_ticks([5, -1], 4096)
    with pytest.raises(ValueError, match=r"^tick samples must be in 0\.\.4095 on a wrapping encoder$"):
        unwrap_ticks([4096], 4096)
    assert unwrap_ticks([0, 4095], 4096).tolist() == [0, -1]  # both ends are valid readings


def test_unwrapped_ticks_are_int64_with_and_without_a_seam():
    wrapped = unwrap_ticks([4080, 4094, 3, 20], 4096)
    assert wrapped.dtype == np.int64 and wrapped.tolist() == [4080, 4094, 4099, 4116]
    plain = unwrap_ticks([1000, 10, 1020], None)
    assert plain.dtype == np.int64 and plain.tolist() == [1000, 10, 1020]
    from_floats = unwrap_ticks(np.array([512.0, 100.0]), None)
    assert from_floats.dtype == np.int64 and from_floats.tolist() == [512, 100]


def test_the_recorded_range_keeps_the_first_and_the_last_sample():
    rec = record_range([100, 200, 300, 250], XL330)
    assert (rec.lo, rec.hi, rec.first, rec.last, rec.modulus) == (100, 300, 100, 250, 4096)


def test_a_range_that_touches_tick_0_or_4095_has_not_crossed_the_seam():
    assert record_range([0, 100], XL330).crossed_seam is False
    assert record_range([4095, 4000], XL330).crossed_seam is False
    assert record_range([0, 4095], XL330).crossed_seam is True  # one tick down across the seam


def test_the_encoder_modulus_is_the_tick_span_also_for_a_range_not_starting_at_0():
    assert encoder_modulus(SIGNED) == 4096
    assert encoder_modulus(replace(SCS, tick_range=(-512, 511))) is None  # 1024 ticks over 300°


# -- the centring shift ---------------------------------------------------------------------------


def test_a_range_exactly_as_wide_as_the_tick_range_is_accepted():
    rec = record_range([0, 1000, 2000, 3000, 4095], XL330)
    assert (rec.lo, rec.hi, rec.span, rec.crossed_seam) == (0, 4095, 4095, False)
    assert centering_shift(rec, XL330) == 0
    res = calibrate_servo(rec, XL330, center=True)
    assert res.as_dict() == {"zero": 2048, "direction": 1, "min": 0, "max": 4095}
    with pytest.raises(SafetyError, match=r"^recorded range 4096 ticks is wider than the xl330-m288"):
        centering_shift(_rec(0, 4096, 4096, True), XL330)


def test_the_centring_shift_is_an_int_normalised_to_half_a_turn():
    shift = centering_shift(record_range([1500, 1800, 2600, 2200], XL330), XL330)
    assert type(shift) is int and shift == -2
    # centred on the seam (unwrapped -100..99): half a turn away, normalised to -2048
    shift = centering_shift(_rec(-100, 99, 4096, True), XL330)
    assert type(shift) is int and shift == -2048


def test_a_300_degree_servo_out_of_its_range_cannot_be_shifted_and_says_so():
    rec = record_range([1000, 1100], SCS)
    assert rec.crossed_seam
    with pytest.raises(
        SafetyError, match=r"^scs0009 does not wrap; a range outside 0\.\.1023 cannot be shifted$"
    ):
        centering_shift(rec, SCS)


def test_the_sts_homing_offset_clamps_half_a_turn_to_2047_exactly():
    samples = [4000, 4095, 0, 96]  # centred on the seam: -2048 would be needed
    rec = record_range(samples, STS)
    assert centering_shift(rec, STS) == -2047
    res = calibrate_servo(rec, STS)
    assert res.shift == -2047
    assert res.as_dict() == {"zero": 2049, "direction": 1, "min": 1953, "max": 2145}
    # a shift that the register holds is kept as it is
    assert centering_shift(_rec(-99, 101, 4096, True), STS) == 2047


def test_only_a_sign_magnitude_homing_offset_clamps_the_shift():
    # a two's complement 12-bit register holds -2048: nothing to clamp (the same shift on an STS is)
    twos = replace(STS.reg("homing_offset"), sign_magnitude=False)
    model = replace(STS, registers=MappingProxyType({**STS.registers, "homing_offset": twos}))
    assert centering_shift(_rec(-100, 99, 4096, True), model) == -2048
    unsigned = replace(STS.reg("homing_offset"), sign_bit=None, sign_magnitude=False)
    model = replace(STS, registers=MappingProxyType({**STS.registers, "homing_offset": unsigned}))
    assert centering_shift(_rec(-100, 99, 4096, True), model) == -2048


def test_a_signed_tick_range_is_centred_on_its_own_centre_tick():
    assert SIGNED.center_tick == 0
    assert centering_shift(_rec(100, 300, 4096, False), SIGNED) == -200
    with pytest.raises(SafetyError, match="wider"):
        centering_shift(_rec(0, 4096, 4096, True), SIGNED)


# -- calibrate_servo ------------------------------------------------------------------------------


def test_the_zero_pose_tick_is_taken_as_it_is_without_an_offset():
    rec = record_range([1500, 1800, 2600, 2200], XL330)
    res = calibrate_servo(rec, XL330, zero=1600)
    assert res.as_dict() == {"zero": 1600, "direction": 1, "min": 1500, "max": 2600}
    res = calibrate_servo(rec, XL330, zero=1600, direction=-1)
    assert res.as_dict() == {"zero": 1600, "direction": -1, "min": 1500, "max": 2600}


def test_a_margin_of_up_to_half_the_span_is_accepted():
    rec = record_range([1500, 2600], XL330)  # span 1100
    assert calibrate_servo(rec, XL330, margin=500).as_dict() == {
        "zero": 2050,
        "direction": 1,
        "min": 2000,
        "max": 2100,
    }
    res = calibrate_servo(rec, XL330, margin=550)
    assert (res.calibration.min, res.calibration.max) == (2050, 2050)
    with pytest.raises(SafetyError, match=r"^margin 551 ticks does not fit a recorded range of 1100 ticks$"):
        calibrate_servo(rec, XL330, margin=551)


def test_a_zero_pose_on_tick_0_or_4095_is_accepted():
    assert calibrate_servo(record_range([0, 1000], XL330), XL330, zero=0).calibration.zero == 0
    assert calibrate_servo(record_range([3000, 4095], XL330), XL330, zero=4095).calibration.zero == 4095


def test_a_zero_pose_outside_the_tick_range_is_refused_naming_the_tick():
    rec = record_range([0, 1000], XL330)
    with pytest.raises(
        SafetyError, match=r"^zero tick -1 falls outside the xl330-m288 tick range 0\.\.4095$"
    ):
        calibrate_servo(rec, XL330, zero=-1)


@pytest.mark.parametrize(("lo", "hi"), [(-10, 500), (10, 1100)])
def test_a_range_past_either_end_is_refused_even_when_not_marked_as_crossing(lo, hi):
    with pytest.raises(
        SafetyError, match=rf"^recorded range \[{lo}, {hi}\] does not fit the scs0009 tick range 0\.\.1023$"
    ):
        calibrate_servo(_rec(lo, hi), SCS)


def test_a_signed_tick_range_keeps_a_range_around_0_where_it_is():
    res = calibrate_servo(_rec(-100, 100, 4096), SIGNED)
    assert res.shift == 0
    assert res.as_dict() == {"zero": 0, "direction": 1, "min": -100, "max": 100}
    # the centre of a range of negative ticks rounds like floor((lo + hi + 1) / 2)
    res = calibrate_servo(_rec(-300, -100, 4096), SIGNED)
    assert res.as_dict() == {"zero": -200, "direction": 1, "min": -300, "max": -100}
    assert calibrate_servo(_rec(-300, -101, 4096), SIGNED).calibration.zero == -200
    assert calibrate_servo(_rec(-300, -102, 4096), SIGNED).calibration.zero == -201


def test_direction_error_says_exactly_what_is_wrong():
    with pytest.raises(
        SafetyError, match=r"^the servo did not move between the two readings; direction unknown$"
    ):
        direction_from_motion(100, 100)
    assert direction_from_motion(100, 101) == 1 and direction_from_motion(100, 99) == -1


# -- check_range ----------------------------------------------------------------------------------


def test_a_fresh_calibration_replaces_the_zero_of_the_hand_file():
    jmap = JointMap(_hand(zero=2048))
    chk = check_range(jmap, 4, 0, 4095, calibration=Calibration(zero=1000, direction=1, min=0, max=4095))
    assert chk.needed == pytest.approx((1000.0, 1000 + 0.5 / RPT))
    chk = check_range(jmap, 4, 0, 4095, calibration=Calibration(zero=3000, direction=-1, min=0, max=4095))
    assert chk.needed == pytest.approx((3000 - 0.5 / RPT, 3000.0))


def test_a_negative_ratio_maps_the_joint_box_ends_the_other_way():
    jmap = JointMap(_hand(ratio=-2.0, lo=-0.3, hi=0.5))  # servo angle in [-1.0, 0.6]
    chk = check_range(jmap, 4, 0, 4095)
    assert chk.needed == pytest.approx((2048 - 1.0 / RPT, 2048 + 0.6 / RPT))
    assert chk.ok and chk.servo_id == 4 and chk.available == (0, 4095)


def test_check_range_allows_exactly_half_a_tick_past_either_end():
    half = 0.5 * RPT  # joint limits of ±half a tick: ticks needed 2047.5 .. 2048.5
    jmap = JointMap(_hand(lo=-half, hi=half))
    assert check_range(jmap, 4, 0, 4095).needed == (2047.5, 2048.5)
    assert check_range(jmap, 4, 2048, 2048).ok
    # one tick narrower on either side: half a tick past the margin
    low = check_range(jmap, 4, 2049, 4095)
    assert low.servo_id == 4 and low.available == (2049, 4095)
    assert len(low.problems) == 1 and low.problems[0].startswith(
        "servo 4 (index_proximal_x): joint limits need 2048 ticks, below the range's low end 2049 by 2"
    )
    high = check_range(jmap, 4, 0, 2047)
    assert high.available == (0, 2047)
    assert len(high.problems) == 1 and high.problems[0].startswith(
        "servo 4 (index_proximal_x): joint limits need 2048 ticks, above the range's high end 2047 by 2"
    )


def test_check_range_problems_give_the_ticks_needed_and_by_how_much():
    jmap = JointMap(_hand(lo=0.0, hi=0.5))  # needs 2048 .. 2373.9 ticks
    chk = check_range(jmap, 4, 2100, 2300)
    assert chk.problems == (
        "servo 4 (index_proximal_x): joint limits need 2048 ticks, below the range's low end 2100 by 52",
        "servo 4 (index_proximal_x): joint limits need 2374 ticks, above the range's high end 2300 by 74",
    )
    assert check_range(jmap, 4, 2048, 2374).ok


# -- editing hand-file text -----------------------------------------------------------------------


def test_numbers_of_other_widths_are_all_replaced_in_place():
    text = "servos:\n  - id: 3\n    calibration: {zero: 10, direction: 1, min: 0, max: 20}  # old\n"
    out = set_calibration_in_text(text, 3, {"max": 1000, "zero": 512, "direction": -1, "min": 100})
    assert (
        out == "servos:\n  - id: 3\n    calibration: {zero: 512, direction: -1, min: 100, max: 1000}  # old\n"
    )


def test_unparsable_text_and_a_missing_servos_list_are_hand_file_errors():
    with pytest.raises(HandFileError, match=r"^cannot parse hand file: "):
        set_calibration_in_text("servos: [\n", 3, {"zero": 1})
    for text in ("name: x\n", "servos: {id: 3}\n"):
        with pytest.raises(HandFileError, match=r"^no 'servos' list in the hand file$"):
            set_calibration_in_text(text, 3, {"zero": 1})


# -- a servo that had no calibration: the line is added -------------------------------------------

_NOMINAL = (
    "servos:\n  - id: 3\n    model: xl330\n    joints: {index_proximal_x: 1}\n  - id: 4\n    model: xl330\n"
)
_FOUR = {"zero": 500, "direction": -1, "min": 250, "max": 760}


def test_a_whole_calibration_line_is_added_after_the_servos_last_key_at_its_indentation():
    out = set_calibration_in_text(_NOMINAL, 3, _FOUR)
    assert out == (
        "servos:\n  - id: 3\n    model: xl330\n    joints: {index_proximal_x: 1}\n"
        "    calibration: {zero: 500, direction: -1, min: 250, max: 760}\n"
        "  - id: 4\n    model: xl330\n"
    )
    # the last servo, at the end of a text without a final newline
    last = set_calibration_in_text(_NOMINAL.rstrip("\n"), 4, _FOUR)
    assert last.endswith(
        "  - id: 4\n    model: xl330\n    calibration: {zero: 500, direction: -1, min: 250, max: 760}"
    )


def test_the_line_goes_after_a_nested_block_value_not_inside_it():
    text = "servos:\n  - id: 3\n    joints:\n      index_proximal_x: 1\n\n  - id: 4\n"
    out = set_calibration_in_text(text, 3, _FOUR)
    assert out == (
        "servos:\n  - id: 3\n    joints:\n      index_proximal_x: 1\n"
        "    calibration: {zero: 500, direction: -1, min: 250, max: 760}\n\n  - id: 4\n"
    )


@pytest.mark.parametrize("left_out", ["zero", "direction", "min", "max"])
def test_a_new_calibration_needs_all_four_numbers_and_names_the_missing(left_out):
    values = {k: v for k, v in _FOUR.items() if k != left_out}
    with pytest.raises(HandFileError) as err:
        set_calibration_in_text(_NOMINAL, 3, values)
    assert str(err.value) == f"servo 3 has no calibration yet: {left_out} must be given"
    with pytest.raises(HandFileError, match="servo 3 has no calibration yet: min, max must be given"):
        set_calibration_in_text(_NOMINAL, 3, {"zero": 1, "direction": 1})


def test_a_servo_not_in_the_text_is_an_error_not_another_servos_calibration():
    # (before: the loop's last servo, 4, got servo 9's numbers)
    with pytest.raises(HandFileError) as err:
        set_calibration_in_text(_NOMINAL, 9, _FOUR)
    assert str(err.value) == "servo 9 with a calibration mapping not found in the hand file"


def test_a_flow_style_servo_gets_no_line_inserted():
    text = "servos:\n  - {id: 3, model: xl330}\n"
    with pytest.raises(HandFileError, match="servo 3 with a calibration mapping not found"):
        set_calibration_in_text(text, 3, _FOUR)
    with pytest.raises(HandFileError, match="cannot parse hand file"):
        set_calibration_in_text("servos: [\n", 3, _FOUR)


def test_a_servo_of_one_key_gets_the_line_at_that_keys_indentation():
    out = set_calibration_in_text("servos:\n  - id: 3\n", 3, _FOUR)
    assert out == "servos:\n  - id: 3\n    calibration: {zero: 500, direction: -1, min: 250, max: 760}\n"
