"""A hand file's ``models:`` section (a servo added or overridden without code) and a bus's
``sync_read`` setting: parsed, checked like the shipped model data, reported with file:line: field."""

from __future__ import annotations

import pytest
from test_handfile import BASE, expect, line_of

from bridge.errors import HandFileError
from bridge.handfile import parse_hand
from bridge.servo_models import MODELS, get_model

MODELS_SECTION = """\
models:
  acme-x1:
    like: xl330-m288
    model_number: 4321
    sources: {model_number: the Acme X1 datasheet}
"""


def with_models(section: str, base: str = BASE) -> str:
    return section + base.replace("model: xl330-m288", "model: acme-x1", 1)


def test_a_model_like_a_shipped_one_with_its_own_number():
    hand = parse_hand(with_models(MODELS_SECTION), "hand.yaml")
    m = hand.servo(1).model
    base = get_model("xl330-m288")
    assert (m.name, m.model_number, m.protocol, m.registers) == (
        "acme-x1",
        4321,
        "dynamixel2",
        base.registers,
    )
    assert m.sources["model_number"] == "the Acme X1 datasheet"
    assert m.sources["sync_read"] == base.sources["sync_read"]  # facts not restated keep their source
    assert m.defined_at == "hand.yaml:2"
    assert hand.servo(2).model is base
    assert "acme-x1" not in MODELS  # a hand's models live in the hand


def test_a_model_from_a_shipped_family_needs_every_fact_and_its_source():
    section = """\
models:
  acme-x2:
    family: x_series
    model_number: 4322
    ticks_per_rev: 4096
    tick_range: [0, 4095]
    load_register: present_current
    load_unit: 1 mA
    sync_read: true
    fast_sync_read: false
    sources: {model_number: datasheet, sync_read: datasheet}
    emulator: {max_speed_rpm: 60, contact_load: 100}
"""
    text = section + BASE.replace("model: xl330-m288", "model: acme-x2", 1)
    expect(
        text,
        line_of(text, "sources: {model_number"),
        "models.acme-x2.sources.fast_sync_read",
        "missing: where",
    )
    fixed = text.replace("sync_read: datasheet}", "sync_read: datasheet, fast_sync_read: datasheet}")
    hand = parse_hand(fixed, "hand.yaml")
    assert hand.servo(1).model.reg("present_position").address == 132


def test_overriding_a_shipped_model_by_name():
    text = "models:\n  sts3032: {like: sts3032, model_number: 9999}\n" + BASE.replace(
        "model: xl330-m288", "model: sts3032"
    ).replace("bus: main", "bus: feet")
    hand = parse_hand(text, "hand.yaml")
    assert hand.servo(1).model.model_number == 9999
    assert get_model("sts3032").model_number is None


@pytest.mark.parametrize(
    ("change", "field", "fragment"),
    [
        ("model_number: 4321", "models.acme-x1.model_number", "is not a whole number 0..65535"),
        ("like: xl330-m288", "models.acme-x1.like", "unknown model 'xl330-m999'"),
        ("sources:", "models.acme-x1.colour", "unknown key"),
    ],
)
def test_a_wrong_model_entry_is_refused_with_line_and_field(change, field, fragment):
    bad = {
        "model_number: 4321": "model_number: 4321.5",
        "like: xl330-m288": "like: xl330-m999",
        "sources:": "colour: red\n    sources:",
    }[change]
    text = with_models(MODELS_SECTION.replace(change, bad))
    key = bad.split(":")[0].strip().split("\n")[0]
    expect(text, line_of(text, key + ":"), field, fragment)


def test_protocol_facts_of_a_hand_model_are_checked():
    section = MODELS_SECTION.replace("model_number: 4321", "model_number: 4321\n    fast_sync_read: true")
    section = section.replace("like: xl330-m288", "like: sts3215")
    text = with_models(section).replace("bus: main", "bus: feet", 1)
    expect(text, line_of(text, "fast_sync_read: true"), "models.acme-x1.fast_sync_read", "Dynamixel 2.0")


@pytest.mark.parametrize(
    ("value", "mode"), [("auto", "auto"), ("on", "on"), ("off", "off"), ('"off"', "off")]
)
def test_bus_sync_read_setting(value, mode):
    text = BASE.replace("baud: 1000000}", f"baud: 1000000, sync_read: {value}}}", 1)
    assert parse_hand(text, "hand.yaml").buses["main"].sync_read == mode
    assert parse_hand(BASE, "hand.yaml").buses["main"].sync_read == "auto"


def test_a_wrong_sync_read_setting_is_refused():
    text = BASE.replace("baud: 1000000}", "baud: 1000000, sync_read: sometimes}", 1)
    expect(text, 3, "buses.main.sync_read", "'sometimes' is not one of auto, on, off")


def test_a_models_section_that_is_not_a_mapping_is_refused_at_its_line():
    text = "models: [acme-x1]\n" + BASE
    expect(text, 1, "models", "must be a mapping, got list")
    with pytest.raises(HandFileError) as info:
        parse_hand(text, "hand.yaml")
    assert str(info.value) == "hand.yaml:1: models: must be a mapping, got list"
