"""The hand file's health: section (bridge.health): defaults, values, and every bad value named with
file:line and field."""

import pytest
from test_handfile import BASE, line_of
from test_handfile import problems as hand_problems

from bridge.buses.base import Reading
from bridge.handfile import parse_hand
from bridge.health import DEFAULT_EVERY, DEFAULT_MAX_TEMPERATURE_C, HealthLimits, problems


def test_defaults_when_the_section_is_left_out():
    h = parse_hand(BASE, "hand.yaml").health
    assert h == HealthLimits(DEFAULT_EVERY, DEFAULT_MAX_TEMPERATURE_C, None, None)
    assert (DEFAULT_EVERY, DEFAULT_MAX_TEMPERATURE_C) == (50, 60.0)


def test_values_are_read():
    text = BASE + "health: {every: 7, max_temperature: 65, min_voltage: 6.5, max_voltage: 8.4}\n"
    assert parse_hand(text, "hand.yaml").health == HealthLimits(7, 65.0, 6.5, 8.4)


@pytest.mark.parametrize(
    ("section", "field", "message"),
    [
        ("{every: 0}", "health.every", "must be 1..100000 cycles, got 0"),
        ("{every: 2.5}", "health.every", "must be an integer, got 2.5"),
        ("{max_temperature: -3}", "health.max_temperature", "must be > 0, got -3"),
        ("{min_voltage: 7, max_voltage: 6}", "health.max_voltage", "must be > health.min_voltage 7, got 6"),
        ("{volts: 5}", "health.volts", "unknown key; expected one of: every, max_temperature"),
        ("[50]", "health", "must be a mapping, got list"),
    ],
)
def test_bad_values_are_named_with_their_line(section, field, message):
    text = BASE + f"health: {section}\n"
    (line,) = hand_problems(text)
    assert line.startswith(f"hand.yaml:{line_of(text, 'health:')}: {field}: {message}")


def _t(value, ok=True):
    return Reading(value if ok else None, ok, 0.0 if ok else None)


def test_problems_are_the_servos_past_a_limit_and_a_failed_read_is_none():
    limits = HealthLimits(10, 60.0, 6.0, 8.4)
    temps = {1: _t(60), 2: _t(61), 3: _t(None, ok=False), 4: _t(30)}
    volts = {1: 7.0, 2: 7.0, 3: None, 4: 5.9}
    assert problems(limits, temps, volts) == [
        (2, "temperature 61 °C > health.max_temperature 60 °C"),
        (4, "input voltage 5.9 V < health.min_voltage 6 V"),
    ]
    assert problems(limits, {1: _t(40)}, {1: 8.5}) == [(1, "input voltage 8.5 V > health.max_voltage 8.4 V")]


def test_a_reading_that_is_not_fresh_is_never_judged_even_with_a_value():
    # a failed read may carry the last good value (ok=False): a stale 90 °C is not this read's
    stale = Reading(90, False, None, error="no reply")
    assert problems(HealthLimits(10, 60.0, 6.0, 8.4), {1: stale}, {1: 1.0}) == []


def test_a_servo_without_a_voltage_does_not_end_the_check_of_the_others():
    limits = HealthLimits(10, 60.0, 6.0, 8.4)
    temps = {1: _t(30), 2: _t(70), 3: _t(30)}
    assert problems(limits, temps, {1: None, 2: 7.0, 3: 9.0}) == [
        (2, "temperature 70 °C > health.max_temperature 60 °C"),
        (3, "input voltage 9.0 V > health.max_voltage 8.4 V"),
    ]


def test_a_voltage_exactly_at_either_limit_is_inside_the_window():
    limits = HealthLimits(10, 60.0, 6.0, 8.4)
    assert problems(limits, {1: _t(30), 2: _t(30)}, {1: 6.0, 2: 8.4}) == []


# -- the exact lines, and the edges (tools/mutate.py) ---------------------------------------------


def _health(section: str):
    return parse_hand(BASE + f"health: {section}\n", "hand.yaml").health


def test_each_value_is_read_alone_and_the_rest_keep_their_defaults():
    assert _health("{}") == HealthLimits()
    assert _health("{every: 1}") == HealthLimits(every=1)
    assert _health("{every: 100000}") == HealthLimits(every=100000)
    assert _health("{max_temperature: 0.5}") == HealthLimits(max_temperature=0.5)
    assert _health("{min_voltage: 6}") == HealthLimits(min_voltage=6.0)
    assert _health("{max_voltage: 8.4}") == HealthLimits(max_voltage=8.4)
    assert _health("{min_voltage: 6.99, max_voltage: 7}") == HealthLimits(min_voltage=6.99, max_voltage=7.0)
    assert type(_health("{max_temperature: 65}").max_temperature) is float


def test_every_bad_health_value_is_one_exact_line():
    text = BASE + (
        "health: {every: 100001, max_temperature: 0, min_voltage: x, max_voltage: .inf, volts: 5}\n"
    )
    assert hand_problems(text) == [
        "hand.yaml:24: health.volts: unknown key; expected one of: every, max_temperature, min_voltage, "
        "max_voltage",
        "hand.yaml:24: health.every: must be 1..100000 cycles, got 100001",
        "hand.yaml:24: health.max_temperature: must be > 0, got 0",
        "hand.yaml:24: health.min_voltage: must be a number, got 'x'",
        "hand.yaml:24: health.max_voltage: must be finite, got inf",
    ]
    assert hand_problems(BASE + "health: {every: -1, min_voltage: 7.5, max_voltage: 7.5}\n") == [
        "hand.yaml:24: health.every: must be 1..100000 cycles, got -1",
        "hand.yaml:24: health.max_voltage: must be > health.min_voltage 7.5, got 7.5",
    ]
    assert hand_problems(BASE + "health: {every: '5', min_voltage: -1, max_voltage: 6}\n") == [
        "hand.yaml:24: health.every: must be an integer, got '5'",
        "hand.yaml:24: health.min_voltage: must be > 0, got -1",
    ]
    assert hand_problems(BASE + "health: 5\n") == ["hand.yaml:24: health: must be a mapping, got int"]
