"""The hand file, pinned down where mutation testing (tools/mutate.py) found its tests loose: the exact
text of each problem (file:line, field, message, the lists it names), file-level problems sorting
first, the edges of the positive-number and baud checks, how a servo is named, and what load_hand
passes on (the path, the sha256 of the bytes)."""

from __future__ import annotations

import hashlib

import pytest

from bridge.errors import HandFileError
from bridge.handfile import load_hand, parse_hand

BUSES = """\
buses:
  main: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 1000000}
  feet: {protocol: feetech-sts, port: /dev/ttyUSB1, baud: 1000000}
"""
BASE = f"""\
name: test
{BUSES}speed_limit: 3.0
joints:
  index_proximal_x: [-0.3, 1.6]
  index_proximal_y: [-0.35, 0.35]
unmapped: [palm, thumb, middle, ring, pinky, index_intermediate_x, index_distal_x]
servos:
  - id: 1
    model: xl330-m288
    bus: main
    name: index_flex
    joints: {{index_proximal_x: 1.0}}
    calibration: {{zero: 2048, direction: 1, min: 1500, max: 3200}}
    load_threshold: 300
  - id: 2
    model: xl330-m288
    bus: main
    joints: {{index_proximal_y: 1.0}}
    offset: 0.1
    calibration: {{zero: 2048, direction: -1, min: 1700, max: 2400}}
"""
CAL1 = "calibration: {zero: 2048, direction: 1, min: 1500, max: 3200}"
STS_BAUDS = "4800, 9600, 14400, 19200, 38400, 57600, 115200, 128000, 250000, 500000, 1000000"


def problems(text: str, file: str = "hand.yaml") -> list[str]:
    with pytest.raises(HandFileError) as info:
        parse_hand(text, file)
    assert str(info.value).splitlines() == info.value.problems
    return info.value.problems


# -- the Hand's own methods -----------------------------------------------------------------------


def test_a_servo_is_named_by_id_and_joints_and_by_its_name_only_when_it_differs():
    hand = parse_hand(BASE.replace("name: index_flex", "name: index_proximal_x"), "hand.yaml")
    assert [s.describe() for s in hand.servos] == ["servo 1 (index_proximal_x)", "servo 2 (index_proximal_y)"]
    hand = parse_hand(BASE, "hand.yaml")
    assert hand.servos[0].describe() == "servo 1 (index_flex: index_proximal_x)"


def test_an_unknown_servo_id_is_a_key_error_naming_the_hand_and_the_id():
    with pytest.raises(KeyError) as info:
        parse_hand(BASE, "hand.yaml").servo(9)
    assert info.value.args == ("hand test has no servo 9",)


def test_bus_name_errors_name_the_file_the_field_and_the_buses():
    hand = parse_hand(BASE, "hand.yaml")
    with pytest.raises(HandFileError) as info:
        hand.bus_name()
    assert str(info.value) == "hand.yaml: buses: the hand has 2 buses (main, feet); name one"
    assert (info.value.where, info.value.key) == ("hand.yaml", "buses")
    with pytest.raises(HandFileError) as info:
        hand.bus_name("nope")
    assert str(info.value) == "hand.yaml: buses: no bus 'nope'; buses: main, feet"
    assert (info.value.where, info.value.key) == ("hand.yaml", "buses")
    assert hand.bus_name("feet") == "feet"


def test_with_port_errors_name_the_option():
    hand = parse_hand(BASE, "hand.yaml")
    with pytest.raises(HandFileError) as info:
        hand.with_port(" ", bus="main")
    assert str(info.value) == "--port: the port must be a non-empty string"
    for baud in (0, -5, 1.5, True):
        with pytest.raises(HandFileError) as info:
            hand.with_port(baud=baud, bus="main")
        assert str(info.value) == f"--baud: baud must be a positive integer, got {baud!r}"
    with pytest.raises(HandFileError) as info:
        hand.with_port(baud=1234, bus="feet")
    assert str(info.value) == f"--baud: baud 1234 is not one feetech-sts accepts: {STS_BAUDS}"


def test_a_mock_bus_takes_any_positive_integer_baud_and_no_other():
    mock = parse_hand(BASE, "hand.yaml").with_mock_buses()
    assert mock.with_port(baud=1, bus="main").buses["main"].baud == 1
    for baud in (0, 1.5):
        with pytest.raises(HandFileError, match=r"^--baud: baud must be a positive integer, got "):
            mock.with_port(baud=baud, bus="main")


def test_load_hand_keeps_the_path_and_the_sha256_of_the_bytes(tmp_path):
    path = tmp_path / "my_hand.yaml"
    raw = BASE.replace("name: test\n", "").encode("utf-8")
    path.write_bytes(raw)
    hand = load_hand(path)
    assert hand.path == str(path) and hand.name == "my_hand"
    assert hand.sha256 == hashlib.sha256(raw).hexdigest()
    path.write_bytes(b"\xef\xbb\xbf" + raw)  # a byte-order mark: the text loses it, the sha256 does not
    assert load_hand(path).sha256 == hashlib.sha256(b"\xef\xbb\xbf" + raw).hexdigest()
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"name: x\n\xff\n")
    with pytest.raises(HandFileError) as info:
        load_hand(bad)
    assert str(info.value) == f"{bad}:2: not UTF-8 text (byte 0xff cannot be decoded)"
    lines = problems(BASE.replace("max: 3200", "max: 9999"), str(path))
    assert lines == [
        f"{path}:16: servos.0.calibration.max: 9999 ticks is outside the xl330-m288 tick range 0..4095"
    ]


# -- the exact text of each problem ---------------------------------------------------------------


def test_file_level_problems_have_no_field_and_sort_before_line_1():
    assert problems("xx: 1\nname: x\n") == [
        "hand.yaml: missing required key 'buses'",
        "hand.yaml: missing required key 'joints'",
        "hand.yaml: missing required key 'servos'",
        "hand.yaml:1: xx: unknown key; expected one of: name, speed_limit, buses, joints, unmapped, servos",
    ]


def test_a_file_name_with_a_colon_still_gives_the_line():
    assert problems(BASE.replace("max: 3200", "max: 9999"), "c:/hands/h.yaml") == [
        "c:/hands/h.yaml:16: servos.0.calibration.max: 9999 ticks is outside the xl330-m288 tick range "
        "0..4095"
    ]


def test_top_level_values_of_the_wrong_kind():
    assert problems(BASE.replace("speed_limit: 3.0", "speed_limit: 0")) == [
        "hand.yaml:5: speed_limit: must be > 0, got 0"
    ]
    assert problems(BASE.replace("name: test", "name: ' '")) == [
        "hand.yaml:1: name: must be a non-empty string, got ' '"
    ]
    assert parse_hand(BASE.replace("speed_limit: 3.0", "speed_limit: 1"), "hand.yaml").speed_limit == 1.0
    assert parse_hand(BASE.replace("speed_limit: 3.0", "speed_limit: 0.5"), "hand.yaml").speed_limit == 0.5


def test_bus_problems_one_line_each():
    undefined = [
        "hand.yaml:11: servos.0.bus: servo on an undefined bus 'main'; buses: none",
        "hand.yaml:18: servos.1.bus: servo on an undefined bus 'main'; buses: none",
    ]
    assert problems(BASE.replace(BUSES, "buses: [a]\n")) == [
        "hand.yaml:2: buses: must be a mapping, got list",
        *undefined,
    ]
    assert problems(BASE.replace(BUSES, "buses: {}\n")) == [
        "hand.yaml:2: buses: no buses defined",
        *undefined,
    ]
    text = BASE.replace(
        "feet: {protocol: feetech-sts, port: /dev/ttyUSB1, baud: 1000000}",
        "feet: {protocol: feetech-sts, port: ' ', baud: 1}\n  3: {protocol: mock}\n  x: [1]\n  y: {port: a}\n"
        "  z: {protocol: mock, baud: 0}\n  w: {protocol: dynamixel2}",
    )
    assert problems(text) == [
        "hand.yaml:4: buses.feet.port: must be a non-empty string, got ' '",
        f"hand.yaml:4: buses.feet.baud: baud 1 is not one feetech-sts accepts: {STS_BAUDS}",
        "hand.yaml:5: buses.3: a bus name must be a string",
        "hand.yaml:6: buses.x: must be a mapping, got list",
        "hand.yaml:7: buses.y: missing required key 'protocol'",
        "hand.yaml:8: buses.z.baud: baud must be a positive integer, got 0",
        "hand.yaml:9: buses.w: missing required key 'port'",
        "hand.yaml:9: buses.w: missing required key 'baud'",
    ]


def test_servo_problems_one_line_each():
    assert problems(BASE.replace("servos:\n  - id: 1", "servos:\n  - 7\n  - id: 1")) == [
        "hand.yaml:11: servos.0: must be a mapping, got int"
    ]
    assert problems(BASE.replace("{index_proximal_x: 1.0}", "[index_proximal_x]")) == [
        "hand.yaml:15: servos.0.joints: must be a mapping, got list"
    ]
    assert problems(BASE.replace("{index_proximal_x: 1.0}", "{}")) == [
        "hand.yaml:15: servos.0.joints: the servo drives no joint"
    ]
    assert problems(BASE.replace("load_threshold: 300", "load_threshold: 0")) == [
        "hand.yaml:17: servos.0.load_threshold: must be > 0, got 0"
    ]
    hand = parse_hand(
        BASE.replace("load_threshold: 300", "load_threshold: 0.5\n    speed_limit: 1"), "hand.yaml"
    )
    assert (hand.servos[0].load_threshold, hand.servos[0].speed_limit) == (0.5, 1.0)


def test_calibration_problems_one_line_each():
    def cal(body: str) -> list[str]:
        return problems(BASE.replace(CAL1, f"calibration: {body}"))

    assert cal("5") == ["hand.yaml:16: servos.0.calibration: must be a mapping, got int"]
    assert cal("{zero: 2048, direction: 1, min: 0, max: 4095, lo: 3}") == [
        "hand.yaml:16: servos.0.calibration.lo: unknown key; expected one of: zero, direction, min, max"
    ]
    assert cal("{zero: 2048, direction: 1, min: 0, max: 4096}") == [
        "hand.yaml:16: servos.0.calibration.max: 4096 ticks is outside the xl330-m288 tick range 0..4095"
    ]
    assert cal("{zero: -1, direction: 1, min: 0, max: 0}") == [
        "hand.yaml:16: servos.0.calibration.zero: -1 ticks is outside the xl330-m288 tick range 0..4095"
    ]
    ok = parse_hand(
        BASE.replace(CAL1, "calibration: {zero: 0, direction: 1, min: 0, max: 4095}"), "hand.yaml"
    )
    assert (ok.servos[0].calibration.min, ok.servos[0].calibration.max) == (0, 4095)


def test_joint_limit_and_unmapped_problems_one_line_each():
    assert problems(BASE.replace("index_proximal_x: [-0.3, 1.6]", "index_proximal_x: [-0.3]")) == [
        "hand.yaml:7: joints.index_proximal_x: limits must be a list [lo, hi] (rad), got [-0.3]"
    ]
    text = BASE.replace(
        "joints:\n  index_proximal_x: [-0.3, 1.6]", "joints: [1]\nfoo:\n  index_proximal_x: [-0.3]"
    )
    assert problems(text) == [
        "hand.yaml:6: joints: must be a mapping, got list",
        "hand.yaml:7: foo: unknown key; expected one of: name, speed_limit, buses, joints, unmapped, servos",
        "hand.yaml:16: servos.0.joints.index_proximal_x: servo 1 (index_flex: index_proximal_x): joint "
        "index_proximal_x has no limits under 'joints:'",
        "hand.yaml:22: servos.1.joints.index_proximal_y: servo 2 (index_proximal_y): joint "
        "index_proximal_y has no limits under 'joints:'",
    ]
    assert problems(BASE.replace("servos:", "servos: {}\nxx:")) == [
        "hand.yaml:10: servos: must be a list of servos, got dict",
        "hand.yaml:11: xx: unknown key; expected one of: name, speed_limit, buses, joints, unmapped, servos",
    ]
