"""The hand file: shipped hands load, and every validation problem is reported with file:line and field."""

from __future__ import annotations

import hashlib
import math

import pytest

from bridge.errors import BridgeError, HandFileError
from bridge.handfile import (
    BAUD_RATES,
    DEFAULT_SPEED_LIMIT,
    Hand,
    load_hand,
    parse_hand,
)
from sim.infra.errors import ConfigError
from sim.infra.paths import config_dir
from sim.names import FINGER_JOINTS, JOINTS, PALM_JOINTS

SHIPPED = ("sim25", "mock25", "differential8", "tendon5")

BASE = """\
name: test
buses:
  main: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 1000000}
  feet: {protocol: feetech-sts, port: /dev/ttyUSB1, baud: 1000000}
speed_limit: 3.0
joints:
  index_proximal_x: [-0.3, 1.6]
  index_proximal_y: [-0.35, 0.35]
unmapped: [palm, thumb, middle, ring, pinky, index_intermediate_x, index_distal_x]
servos:
  - id: 1
    model: xl330-m288
    bus: main
    name: index_flex
    joints: {index_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1500, max: 3200}
    load_threshold: 300
  - id: 2
    model: xl330-m288
    bus: main
    joints: {index_proximal_y: 1.0}
    offset: 0.1
    calibration: {zero: 2048, direction: -1, min: 1700, max: 2400}
"""


def line_of(text: str, needle: str, occurrence: int = 1) -> int:
    """1-based line number of the ``occurrence``-th line containing ``needle``."""
    hits = [i + 1 for i, line in enumerate(text.splitlines()) if needle in line]
    assert len(hits) >= occurrence, f"{needle!r} not in text"
    return hits[occurrence - 1]


def problems(text: str) -> list[str]:
    with pytest.raises(HandFileError) as info:
        parse_hand(text, "hand.yaml")
    return str(info.value).splitlines()


def expect(text: str, line: int, field: str, fragment: str) -> list[str]:
    """Exactly one problem line starts with ``hand.yaml:<line>: <field>:`` and contains ``fragment``."""
    lines = problems(text)
    prefix = f"hand.yaml:{line}: {field}:"
    hits = [p for p in lines if p.startswith(prefix) and fragment in p]
    assert len(hits) == 1, f"expected one {prefix} ...{fragment}... in:\n" + "\n".join(lines)
    return lines


# -- shipped hands ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_hands_load_by_name_and_path(name):
    by_name = load_hand(name)
    path = config_dir() / "hands" / f"{name}.yaml"
    by_path = load_hand(path)
    assert by_name.sha256 == by_path.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert by_name.text == path.read_text(encoding="utf-8")
    assert by_name.name == name
    # every joint is mapped or unmapped, never both
    assert set(by_name.mapped_joints) | set(by_name.unmapped) == set(JOINTS)
    assert not set(by_name.mapped_joints) & set(by_name.unmapped)
    assert set(by_name.joint_limits) == set(by_name.mapped_joints)
    assert len(set(by_name.ids)) == len(by_name.ids)


@pytest.mark.parametrize(
    ("name", "count", "model", "protocol"),
    [
        ("sim25", 25, "xl330-m288", "dynamixel2"),
        ("mock25", 25, "xl330-m288", "mock"),
        ("differential8", 8, "scs0009", "feetech-scs"),
        ("tendon5", 5, "sts3215", "feetech-sts"),
    ],
)
def test_shipped_hand_contents(name, count, model, protocol):
    hand = load_hand(name)
    assert len(hand.servos) == count
    assert hand.ids == tuple(range(1, count + 1))
    assert {s.model.name for s in hand.servos} == {model}
    assert [b.protocol for b in hand.buses.values()] == [protocol]
    assert [b.baud for b in hand.buses.values()] == [1000000]
    assert {s.calibration.zero for s in hand.servos} == {hand.servos[0].model.center_tick}
    assert {s.calibration.direction for s in hand.servos} == {1, -1}  # inversion is exercised
    if count < 25:  # the small hands leave the palm to the arm; the 25-servo ones drive it too
        assert set(PALM_JOINTS) <= set(hand.unmapped)


def test_sim25_and_mock25_drive_all_25_joints_one_servo_each():
    for name in ("sim25", "mock25"):
        hand = load_hand(name)
        assert set(hand.mapped_joints) == set(PALM_JOINTS) | set(FINGER_JOINTS)
        assert hand.unmapped == ()
        assert all(len(s.joints) == 1 for s in hand.servos)
        fingers = [s for s in hand.servos if next(iter(s.joints)) in FINGER_JOINTS]
        assert len(fingers) == 19 and all(next(iter(s.joints.values())) == 1.0 for s in fingers)


def test_differential8_is_four_pairs_flex_plus_spread():
    hand = load_hand("differential8")
    for k, finger in enumerate(("index", "middle", "ring", "pinky")):
        a, b = hand.servos[2 * k], hand.servos[2 * k + 1]
        flex, spread = f"{finger}_proximal_x", f"{finger}_proximal_y"
        assert dict(a.joints) == {flex: 1.0, spread: 1.0}
        assert dict(b.joints) == {flex: -1.0, spread: 1.0}


def test_tendon5_curls_every_flexion_joint_of_a_finger():
    hand = load_hand("tendon5")
    for servo, finger in zip(hand.servos, ("thumb", "index", "middle", "ring", "pinky"), strict=True):
        flexion = [j for j in FINGER_JOINTS if j.startswith(finger) and j.endswith("_x")]
        assert sorted(servo.joints) == sorted(flexion)
        assert servo.offset != 0


def test_parsed_values_and_defaults():
    hand = parse_hand(BASE, "hand.yaml")
    s1, s2 = hand.servos
    assert s1.label == "index_flex" and s2.label == "index_proximal_y"
    assert "servo 1" in s1.describe() and "index_proximal_x" in s1.describe()
    assert s1.offset == 0.0 and s2.offset == 0.1
    assert s1.load_threshold == 300 and s2.load_threshold is None
    assert s1.speed_limit == 3.0
    assert s2.calibration.direction == -1 and s2.calibration.min == 1700
    assert hand.joint_limits["index_proximal_x"] == (-0.3, 1.6)
    assert hand.servo(2) is s2
    assert hand.servos_of_joint("index_proximal_y") == (s2,)
    assert hand.servos_on("feet") == ()
    with pytest.raises(KeyError):
        hand.servo(9)


def test_speed_limit_default_and_per_servo_override():
    text = BASE.replace("speed_limit: 3.0\n", "").replace(
        "    load_threshold: 300\n", "    speed_limit: 1.5\n"
    )
    hand = parse_hand(text, "hand.yaml")
    assert hand.speed_limit == DEFAULT_SPEED_LIMIT
    assert [s.speed_limit for s in hand.servos] == [1.5, DEFAULT_SPEED_LIMIT]


# -- mock buses and port overrides -------------------------------------------------------------


@pytest.mark.parametrize("name", SHIPPED)
def test_with_mock_buses_keeps_the_servos(name):
    hand = load_hand(name)
    mock = hand.with_mock_buses()
    assert isinstance(mock, Hand)
    assert {b.protocol for b in mock.buses.values()} == {"mock"}
    assert mock.servos == hand.servos and mock.joint_limits == hand.joint_limits
    assert [b.port for b in mock.buses.values()] == [b.port for b in hand.buses.values()]
    assert hand.buses != mock.buses or name == "mock25"  # the original is untouched


def test_with_port_overrides_one_bus():
    hand = load_hand("sim25")
    other = hand.with_port("/dev/pts/7", 57600)
    (bus,) = other.buses.values()
    assert (bus.port, bus.baud, bus.protocol) == ("/dev/pts/7", 57600, "dynamixel2")
    assert next(iter(hand.buses.values())).port == "/dev/ttyUSB0"
    assert next(iter(hand.with_port(baud=4000000).buses.values())).port == "/dev/ttyUSB0"
    with pytest.raises(HandFileError, match=r"--baud: baud 1234 is not one dynamixel2 accepts"):
        hand.with_port(baud=1234)
    with pytest.raises(HandFileError, match=r"--port"):
        hand.with_port("")


def test_with_port_needs_a_bus_name_when_there_are_several():
    hand = parse_hand(BASE, "hand.yaml")
    with pytest.raises(HandFileError, match="2 buses"):
        hand.with_port("/dev/x")
    with pytest.raises(HandFileError, match="no bus 'nope'"):
        hand.with_port("/dev/x", bus="nope")
    assert hand.with_port("/dev/x", bus="feet").buses["feet"].port == "/dev/x"


def test_missing_file_is_a_hand_file_error():
    with pytest.raises(HandFileError, match="cannot read hand file"):
        load_hand("/nonexistent/hand.yaml")


# -- validation: each problem with its file:line and field -------------------------------------


def test_error_is_a_bridge_error_and_a_config_error():
    with pytest.raises(HandFileError) as info:
        parse_hand(BASE.replace("model: xl330-m288", "model: nope", 1), "hand.yaml")
    assert isinstance(info.value, BridgeError) and isinstance(info.value, ConfigError)
    assert info.value.problems == str(info.value).splitlines()


def test_duplicate_servo_id():
    text = BASE.replace("  - id: 2", "  - id: 1")
    first = line_of(text, "- id: 1")
    lines = expect(text, line_of(text, "- id: 1", 2), "servos.1.id", "duplicate servo ID 1")
    assert f"first at hand.yaml:{first}" in lines[0]


def test_unknown_joint_in_a_servo_row():
    text = BASE.replace("joints: {index_proximal_x: 1.0}", "joints: {index_proximal_z: 1.0}")
    expect(text, line_of(text, "index_proximal_z"), "servos.0.joints.index_proximal_z", "unknown joint")


def test_unknown_joint_in_limits_and_in_unmapped():
    text = BASE.replace(
        "  index_proximal_y: [-0.35", "  index_sideways: [0.0, 0.1]\n  index_proximal_y: [-0.35"
    )
    expect(text, line_of(text, "index_sideways"), "joints.index_sideways", "unknown joint")
    text = BASE.replace("unmapped: [palm,", "unmapped: [palms,")
    expect(text, line_of(text, "unmapped:"), "unmapped.0", "unknown joint 'palms'")


def test_unknown_model():
    text = BASE.replace("model: xl330-m288", "model: xl999", 1)
    expect(text, line_of(text, "xl999"), "servos.0.model", "unknown servo model 'xl999'")


def test_model_the_bus_protocol_cannot_speak():
    text = BASE.replace("model: xl330-m288", "model: sts3215", 1)
    expect(
        text,
        line_of(text, "sts3215"),
        "servos.0.model",
        "sts3215 speaks feetech-sts; bus 'main' is dynamixel2",
    )
    # the same servo on the Feetech bus is fine
    ok = text.replace("bus: main", "bus: feet", 1).replace(
        "zero: 2048, direction: 1, min: 1500", "zero: 2048, direction: 1, min: 1500"
    )
    assert parse_hand(ok, "hand.yaml").servos[0].model.name == "sts3215"


def test_mock_bus_speaks_every_model():
    text = BASE.replace("protocol: dynamixel2", "protocol: mock").replace(
        "model: xl330-m288", "model: ax-12a", 1
    )
    text = text.replace("min: 1500, max: 3200", "min: 300, max: 900").replace(
        "zero: 2048, direction: 1", "zero: 512, direction: 1"
    )
    hand = parse_hand(text, "hand.yaml")
    assert hand.servos[0].model.name == "ax-12a" and hand.buses["main"].protocol == "mock"


def test_servo_on_an_undefined_bus():
    text = BASE.replace("bus: main", "bus: left", 1)
    expect(text, line_of(text, "bus: left"), "servos.0.bus", "undefined bus 'left'")


def test_joint_mapped_twice_without_coupling():
    text = BASE.replace("joints: {index_proximal_y: 1.0}", "joints: {index_proximal_x: 1.0}")
    text = text.replace("  index_proximal_y: [-0.35, 0.35]\n", "").replace(
        "unmapped: [palm,", "unmapped: [index_proximal_y, palm,"
    )
    lines = expect(
        text, line_of(text, "joints: {index_proximal_x", 2), "servos.1.joints", "linearly dependent"
    )
    assert "servos 1, 2 share joints index_proximal_x" in lines[0]


def test_differential_pair_is_allowed_but_a_dependent_pair_is_not():
    pair = BASE.replace(
        "joints: {index_proximal_x: 1.0}", "joints: {index_proximal_x: 1.0, index_proximal_y: 1.0}"
    )
    pair = pair.replace(
        "joints: {index_proximal_y: 1.0}", "joints: {index_proximal_x: -1.0, index_proximal_y: 1.0}"
    )
    hand = parse_hand(pair, "hand.yaml")
    assert hand.mapped_joints == ("index_proximal_x", "index_proximal_y")
    dependent = pair.replace(
        "{index_proximal_x: -1.0, index_proximal_y: 1.0}", "{index_proximal_x: 2.0, index_proximal_y: 2.0}"
    )
    expect(dependent, line_of(dependent, "index_proximal_x: 2.0"), "servos.1.joints", "rank 1 < 2 servos")


def test_two_tendons_sharing_a_joint_with_independent_rows_are_allowed():
    text = BASE.replace(
        "joints: {index_proximal_x: 1.0}", "joints: {index_proximal_x: 1.0, index_proximal_y: 0.5}"
    )
    hand = parse_hand(text, "hand.yaml")
    assert len(hand.servos_of_joint("index_proximal_y")) == 2


def test_inverted_joint_limits():
    text = BASE.replace("[-0.3, 1.6]", "[1.6, -0.3]")
    expect(text, line_of(text, "[1.6, -0.3]"), "joints.index_proximal_x", "inverted limits: lo 1.6 > hi -0.3")


def test_joint_limits_outside_pi():
    text = BASE.replace("[-0.3, 1.6]", "[-0.3, 3.5]")
    expect(text, line_of(text, "[-0.3, 3.5]"), "joints.index_proximal_x", "hi = 3.5 rad is outside [-π, π]")
    ok = BASE.replace("[-0.3, 1.6]", f"[-0.3, {math.pi}]")
    assert parse_hand(ok, "hand.yaml").joint_limits["index_proximal_x"][1] == math.pi


def test_tick_limits_outside_the_model_range_and_inverted():
    text = BASE.replace("max: 3200", "max: 5000")
    expect(
        text,
        line_of(text, "max: 5000"),
        "servos.0.calibration.max",
        "5000 ticks is outside the xl330-m288 tick range 0..4095",
    )
    text = BASE.replace("min: 1500, max: 3200", "min: 3200, max: 1500")
    expect(
        text, line_of(text, "min: 3200"), "servos.0.calibration", "inverted tick limits: min 3200 > max 1500"
    )
    text = BASE.replace("zero: 2048, direction: 1", "zero: -1, direction: 1")
    expect(text, line_of(text, "zero: -1"), "servos.0.calibration.zero", "outside")


def test_direction_must_be_plus_or_minus_one():
    text = BASE.replace("direction: 1,", "direction: 2,")
    expect(text, line_of(text, "direction: 2"), "servos.0.calibration.direction", "must be 1 or -1, got 2")
    text = BASE.replace("direction: 1,", "direction: true,")
    expect(text, line_of(text, "direction: true"), "servos.0.calibration.direction", "must be an integer")


def test_non_numeric_values():
    text = BASE.replace("{index_proximal_x: 1.0}", "{index_proximal_x: one}")
    expect(
        text, line_of(text, "index_proximal_x: one"), "servos.0.joints.index_proximal_x", "must be a number"
    )
    text = BASE.replace("offset: 0.1", "offset: abc")
    expect(text, line_of(text, "offset: abc"), "servos.1.offset", "must be a number, got 'abc'")
    text = BASE.replace("[-0.3, 1.6]", "[low, 1.6]")
    expect(text, line_of(text, "[low, 1.6]"), "joints.index_proximal_x.0", "must be a number")
    text = BASE.replace("offset: 0.1", "offset: .nan")
    expect(text, line_of(text, "offset: .nan"), "servos.1.offset", "must be finite")
    text = BASE.replace("min: 1500", "min: 1500.5")
    expect(text, line_of(text, "min: 1500.5"), "servos.0.calibration.min", "must be an integer")
    text = BASE.replace("load_threshold: 300", "load_threshold: -3")
    expect(text, line_of(text, "load_threshold: -3"), "servos.0.load_threshold", "must be > 0")
    text = BASE.replace("speed_limit: 3.0", "speed_limit: fast")
    expect(text, line_of(text, "speed_limit: fast"), "speed_limit", "must be a number")


def test_ratio_zero_is_rejected():
    text = BASE.replace("{index_proximal_x: 1.0}", "{index_proximal_x: 0}")
    expect(text, line_of(text, "index_proximal_x: 0}"), "servos.0.joints.index_proximal_x", "ratio 0")


def test_unknown_keys_at_every_level():
    text = BASE.replace("name: test", "name: test\ncolour: red")
    expect(text, line_of(text, "colour"), "colour", "unknown key")
    text = BASE.replace("baud: 1000000}", "baud: 1000000, parity: N}", 1)
    expect(text, line_of(text, "parity"), "buses.main.parity", "unknown key")
    text = BASE.replace("    name: index_flex", "    nmae: index_flex")
    expect(text, line_of(text, "nmae"), "servos.0.nmae", "unknown key")
    text = BASE.replace("max: 3200}", "max: 3200, centre: 2048}")
    expect(text, line_of(text, "centre"), "servos.0.calibration.centre", "unknown key")


def test_missing_required_keys():
    text = BASE.replace("    bus: main\n    name: index_flex\n", "    name: index_flex\n")
    expect(text, line_of(text, "- id: 1"), "servos.0", "missing required key 'bus'")
    text = BASE.replace("zero: 2048, direction: 1, ", "")
    expect(text, line_of(text, "min: 1500"), "servos.0.calibration", "missing required key 'zero'")
    text = BASE.replace(
        "  main: {protocol: dynamixel2, port: /dev/ttyUSB0, ", "  main: {protocol: dynamixel2, "
    )
    expect(text, line_of(text, "main:"), "buses.main", "missing required key 'port'")
    lines = problems("name: x\n")
    assert any("missing required key 'servos'" in p for p in lines)
    assert all(p.startswith("hand.yaml: ") for p in lines)


def test_ids_must_suit_the_protocol():
    text = BASE.replace("  - id: 2", "  - id: 253")
    expect(text, line_of(text, "id: 253"), "servos.1.id", "ID 253 is not valid on dynamixel2 (0..252)")
    ok = text.replace(
        "model: xl330-m288\n    bus: main\n    joints: {index_proximal_y",
        "model: sts3215\n    bus: feet\n    joints: {index_proximal_y",
    )
    assert parse_hand(ok, "hand.yaml").servos[1].id == 253  # Feetech allows 0..253
    text = BASE.replace("  - id: 2", "  - id: 254")
    expect(text, line_of(text, "id: 254"), "servos.1.id", "not valid")


def test_bus_protocol_and_baud():
    text = BASE.replace("protocol: dynamixel2", "protocol: canbus")
    expect(text, line_of(text, "canbus"), "buses.main.protocol", "unknown protocol 'canbus'")
    text = BASE.replace("port: /dev/ttyUSB1, baud: 1000000", "port: /dev/ttyUSB1, baud: 2000000")
    expect(text, line_of(text, "baud: 2000000"), "buses.feet.baud", "not one feetech-sts accepts")
    assert 2000000 in BAUD_RATES["dynamixel2"]


def test_every_joint_must_be_mapped_or_listed():
    text = BASE.replace(
        "unmapped: [palm, thumb, middle, ring, pinky, index_intermediate_x, index_distal_x]",
        "unmapped: [palm, thumb, middle, ring, pinky]",
    )
    expect(
        text,
        line_of(text, "unmapped:"),
        "unmapped",
        "neither mapped by a servo nor listed in 'unmapped': index_intermediate_x, index_distal_x",
    )
    no_key = "\n".join(line for line in BASE.splitlines() if not line.startswith("unmapped")) + "\n"
    assert any("neither mapped" in p and "palm_tx" in p for p in problems(no_key))


def test_mapped_joint_listed_as_unmapped():
    text = BASE.replace("unmapped: [palm,", "unmapped: [index_proximal_x, palm,")
    expect(
        text,
        line_of(text, "unmapped:"),
        "unmapped.0",
        "index_proximal_x is listed as unmapped but servos.0.joints",
    )


def test_mapped_joint_needs_limits_and_unmapped_joint_has_none():
    text = BASE.replace("  index_proximal_y: [-0.35, 0.35]\n", "")
    expect(text, line_of(text, "{index_proximal_y"), "servos.1.joints.index_proximal_y", "has no limits")
    text = BASE.replace("joints:\n", "joints:\n  middle_distal_x: [0.0, 1.0]\n", 1)
    expect(text, line_of(text, "middle_distal_x"), "joints.middle_distal_x", "unmapped joint")


def test_yaml_syntax_error_and_duplicate_key_have_a_line():
    text = BASE.replace(
        "    bus: main\n    name: index_flex", "    bus: main\n    bus: main\n    name: index_flex"
    )
    (line,) = problems(text)
    assert line.startswith(f"hand.yaml:{line_of(text, 'bus: main', 2)}: servos.0.bus: duplicate key")
    (line,) = problems(BASE.replace("[-0.3, 1.6]", "[-0.3, 1.6"))
    assert line.startswith("hand.yaml:") and "YAML syntax error" in line


def test_not_a_mapping():
    (line,) = problems("- 1\n- 2\n")
    assert line.startswith("hand.yaml: ") and "mapping" in line


def test_every_problem_is_reported_at_once_in_line_order():
    text = (
        BASE.replace("protocol: feetech-sts", "protocol: rs485")
        .replace("[-0.3, 1.6]", "[1.6, -0.3]")
        .replace("model: xl330-m288", "model: xl999", 1)
        .replace("  - id: 2", "  - id: 1")
        .replace("max: 2400", "max: 9999")
    )
    lines = problems(text)
    expected = [
        (line_of(text, "rs485"), "buses.feet.protocol"),
        (line_of(text, "[1.6, -0.3]"), "joints.index_proximal_x"),
        (line_of(text, "xl999"), "servos.0.model"),
        (line_of(text, "- id: 1", 2), "servos.1.id"),
        (line_of(text, "max: 9999"), "servos.1.calibration.max"),
    ]
    assert len(lines) == len(expected), "\n".join(lines)
    for got, (line, field) in zip(lines, expected, strict=True):
        assert got.startswith(f"hand.yaml:{line}: {field}: "), got
