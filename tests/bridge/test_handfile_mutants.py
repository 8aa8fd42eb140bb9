"""The hand file, pinned down where mutation testing (tools/mutate.py) found its tests loose: the exact
text of each problem (file:line, field, message, the lists it names), file-level problems sorting
first, the edges of the positive-number and baud checks, how a servo is named, and what load_hand
passes on (the path, the sha256 of the bytes)."""

from __future__ import annotations

import hashlib

import pytest
from test_handfile import BASE

from bridge.errors import HandFileError
from bridge.handfile import Calibration, load_hand, parse_hand
from bridge.servo_models import MODELS

BUSES = """\
buses:
  main: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 1000000}
  feet: {protocol: feetech-sts, port: /dev/ttyUSB1, baud: 1000000}
"""
assert BUSES in BASE  # the buses block of test_handfile's BASE hand, which these tests edit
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
        "hand.yaml:1: xx: unknown key; expected one of: name, speed_limit, models, "
        "setup, buses, joints, unmapped, servos, health",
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
        "hand.yaml:7: foo: unknown key; expected one of: name, speed_limit, models, "
        "setup, buses, joints, unmapped, servos, health",
        "hand.yaml:16: servos.0.joints.index_proximal_x: servo 1 (index_flex: index_proximal_x): joint "
        "index_proximal_x has no limits under 'joints:'",
        "hand.yaml:22: servos.1.joints.index_proximal_y: servo 2 (index_proximal_y): joint "
        "index_proximal_y has no limits under 'joints:'",
    ]
    assert problems(BASE.replace("servos:", "servos: {}\nxx:")) == [
        "hand.yaml:10: servos: must be a list of servos, got dict",
        "hand.yaml:11: xx: unknown key; expected one of: name, speed_limit, models, "
        "setup, buses, joints, unmapped, servos, health",
    ]


def test_every_broken_bus_is_reported_and_keeps_its_protocol_for_its_servos():
    text = BASE.replace(
        "feet: {protocol: feetech-sts, port: /dev/ttyUSB1, baud: 1000000}",
        "v: {protocol: rs485}\n  u: {protocol: mock, baud: fast}\n  feet: {protocol: feetech-sts, port: ''}",
    )
    assert problems(text) == [
        "hand.yaml:4: buses.v.protocol: unknown protocol 'rs485'; known: dynamixel1, dynamixel2, "
        "feetech-sts, feetech-scs, mock",
        "hand.yaml:5: buses.u.baud: baud must be a positive integer, got 'fast'",
        "hand.yaml:6: buses.feet.port: must be a non-empty string, got ''",
        "hand.yaml:6: buses.feet: missing required key 'baud'",
    ]
    # a broken bus still names itself and its protocol to the servos on it
    text = BASE.replace(
        "main: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 1000000}",
        "main: {protocol: feetech-sts, port: ''}",
    ).replace("feet: {", "other: {")
    assert problems(text) == [
        "hand.yaml:3: buses.main.port: must be a non-empty string, got ''",
        "hand.yaml:3: buses.main: missing required key 'baud'",
        "hand.yaml:12: servos.0.model: xl330-m288 speaks dynamixel2; bus 'main' is feetech-sts",
        "hand.yaml:19: servos.1.model: xl330-m288 speaks dynamixel2; bus 'main' is feetech-sts",
    ]


def test_every_broken_joint_limit_is_reported():
    text = BASE.replace(
        "  index_proximal_x: [-0.3, 1.6]\n  index_proximal_y: [-0.35, 0.35]",
        "  index_sideways: [0, 1]\n  index_proximal_x: 5\n  index_proximal_y: [x, 0.35]\n"
        "  index_intermediate_x: [2, 1]",
    )
    assert problems(text) == [
        "hand.yaml:7: joints.index_sideways: unknown joint 'index_sideways'",
        "hand.yaml:8: joints.index_proximal_x: limits must be a list [lo, hi] (rad), got 5",
        "hand.yaml:9: joints.index_proximal_y.0: must be a number, got 'x'",
        "hand.yaml:10: joints.index_intermediate_x: inverted limits: lo 2.0 > hi 1.0",
        "hand.yaml:10: joints.index_intermediate_x: limits for an unmapped joint are never used; "
        "remove them or map index_intermediate_x",
    ]
    assert problems(BASE.replace("[-0.3, 1.6]", "[-0.3, x]")) == [
        "hand.yaml:7: joints.index_proximal_x.1: must be a number, got 'x'"
    ]
    assert problems(BASE.replace("[-0.3, 1.6]", "[-3.2, 3.2]")) == [
        "hand.yaml:7: joints.index_proximal_x: lo = -3.2 rad is outside [-π, π]",
        "hand.yaml:7: joints.index_proximal_x: hi = 3.2 rad is outside [-π, π]",
    ]


def test_joint_limits_of_exactly_pi_and_a_fixed_joint_are_accepted():
    text = BASE.replace("[-0.3, 1.6]", "[-3.141592653589793, 3.141592653589793]").replace(
        "[-0.35, 0.35]", "[0.2, 0.2]"
    )
    assert dict(parse_hand(text, "hand.yaml").joint_limits) == {
        "index_proximal_x": (-3.141592653589793, 3.141592653589793),
        "index_proximal_y": (0.2, 0.2),
    }


def test_unmapped_must_be_a_list():
    lines = problems(BASE.replace("unmapped: [palm,", "unmapped: 3\n#[palm,"))
    assert lines[0] == "hand.yaml:9: unmapped: must be a list of joint or group names, got 3"
    assert lines[1].startswith(
        "hand.yaml:9: unmapped: joints neither mapped by a servo nor listed in 'unmapped': palm_tx, "
    )
    assert len(lines) == 2


MOCK_BASE = BASE.replace("baud: 1000000}\nspeed", "baud: 1000000}\n  m: {protocol: mock}\nspeed")


def _second_servo(sid, model: str, bus: str) -> str:
    return MOCK_BASE.replace(
        "  - id: 2\n    model: xl330-m288\n    bus: main",
        f"  - id: {sid}\n    model: {model}\n    bus: {bus}",
    )


@pytest.mark.parametrize(
    ("sid", "model", "bus", "expected"),
    [
        # on a mock bus the ID follows the model's protocol
        (253, "xl330-m288", "m", ["hand.yaml:19: servos.1.id: ID 253 is not valid on dynamixel2 (0..252)"]),
        (253, "sts3215", "m", []),
        # on a real bus, the bus's protocol (even when the model cannot speak it)
        (
            253,
            "sts3215",
            "main",
            [
                "hand.yaml:19: servos.1.id: ID 253 is not valid on dynamixel2 (0..252)",
                "hand.yaml:20: servos.1.model: sts3215 speaks feetech-sts; bus 'main' is dynamixel2",
            ],
        ),
        # on an undefined bus, the model's protocol
        (
            253,
            "xl330-m288",
            "nobus",
            [
                "hand.yaml:19: servos.1.id: ID 253 is not valid on dynamixel2 (0..252)",
                "hand.yaml:21: servos.1.bus: servo on an undefined bus 'nobus'; buses: main, feet, m",
            ],
        ),
        (
            253,
            "xl330-m288",
            "[main]",
            [
                "hand.yaml:19: servos.1.id: ID 253 is not valid on dynamixel2 (0..252)",
                "hand.yaml:21: servos.1.bus: servo on an undefined bus ['main']; buses: main, feet, m",
            ],
        ),
        # an unknown model on a mock bus: no protocol, no ID check
        (
            300,
            "nope",
            "m",
            ["hand.yaml:20: servos.1.model: unknown servo model 'nope'; known: " + ", ".join(MODELS)],
        ),
        ("x", "xl330-m288", "main", ["hand.yaml:19: servos.1.id: must be an integer, got 'x'"]),
    ],
)
def test_the_id_range_follows_the_bus_protocol_or_else_the_model(sid, model, bus, expected):
    text = _second_servo(sid, model, bus)
    if not expected:
        assert parse_hand(text, "hand.yaml").servos[1].id == sid
    else:
        assert problems(text) == expected


def test_every_broken_servo_is_reported():
    text = MOCK_BASE.replace("servos:\n  - id: 1", "servos:\n  - 7\n  - id: 1").replace(
        "  - id: 2", "  - id: 1"
    )
    assert problems(text + "  - 8\n") == [
        "hand.yaml:12: servos.0: must be a mapping, got int",
        "hand.yaml:20: servos.2.id: duplicate servo ID 1 (first at hand.yaml:13)",
        "hand.yaml:26: servos.3: must be a mapping, got int",
    ]
    assert problems(MOCK_BASE.split("servos:")[0] + "servos: []\n") == [
        "hand.yaml:10: unmapped: joints neither mapped by a servo nor listed in 'unmapped': "
        "index_proximal_x, index_proximal_y",
        "hand.yaml:11: servos: no servos defined",
    ]


def test_unmapped_problems_name_the_entry_that_listed_the_joint():
    assert problems(BASE.replace("unmapped: [palm,", "unmapped: [nope, palm,")) == [
        "hand.yaml:9: unmapped.0: unknown joint 'nope' (a joint name or a group: palm, thumb, index, middle, "
        "ring, pinky)"
    ]
    text = BASE.replace("unmapped: [palm,", "unmapped: [index, palm,").replace(
        ", index_intermediate_x, index_distal_x]", "]"
    )
    assert problems(text) == [
        "hand.yaml:9: unmapped.0: joint index_proximal_x is listed as unmapped but "
        "servos.0.joints.index_proximal_x maps it",
        "hand.yaml:9: unmapped.0: joint index_proximal_y is listed as unmapped but "
        "servos.1.joints.index_proximal_y maps it",
    ]


def test_servo_fields_at_their_edges():
    assert parse_hand(BASE.replace("  - id: 2", "  - id: 0"), "hand.yaml").ids == (1, 0)
    assert problems(BASE.replace("name: index_flex", "name: ' '")) == [
        "hand.yaml:14: servos.0.name: must be a non-empty string, got ' '"
    ]
    assert problems(BASE.replace("name: index_flex", "name: 5")) == [
        "hand.yaml:14: servos.0.name: must be a non-empty string, got 5"
    ]
    assert problems(BASE.replace("load_threshold: 300", "speed_limit: 0")) == [
        "hand.yaml:17: servos.0.speed_limit: must be > 0, got 0"
    ]


def test_a_missing_row_or_calibration_is_one_problem_not_two():
    assert problems(BASE.replace("    joints: {index_proximal_x: 1.0}\n", "")) == [
        "hand.yaml:11: servos.0: missing required key 'joints'"
    ]
    # calibration may be left out before the first calibration (issue 11): the model's nominal values
    uncalibrated = parse_hand(BASE.replace(f"    {CAL1}\n", ""), "hand.yaml")
    assert [s.id for s in uncalibrated.uncalibrated] == [1]


def test_every_broken_entry_of_a_row_is_reported():
    text = BASE.replace(
        "{index_proximal_x: 1.0}",
        "{index_sideways: 1.0, index_proximal_x: one, index_proximal_y: 0, ring_distal_x: 0}",
    )
    assert problems(text) == [
        "hand.yaml:15: servos.0.joints.index_sideways: unknown joint 'index_sideways'",
        "hand.yaml:15: servos.0.joints.index_proximal_x: must be a number, got 'one'",
        "hand.yaml:15: servos.0.joints.index_proximal_y: ratio 0 maps nothing; remove the joint from this "
        "servo",
        "hand.yaml:15: servos.0.joints.ring_distal_x: ratio 0 maps nothing; remove the joint from this servo",
    ]


def test_every_broken_calibration_number_is_reported():
    assert problems(BASE.replace(CAL1, "calibration: {direction: 2, min: 5000, max: 10}")) == [
        "hand.yaml:16: servos.0.calibration: missing required key 'zero'",
        "hand.yaml:16: servos.0.calibration.direction: must be 1 or -1, got 2",
        "hand.yaml:16: servos.0.calibration.min: 5000 ticks is outside the xl330-m288 tick range 0..4095",
    ]
    assert problems(BASE.replace(CAL1, "calibration: {zero: x, direction: 1, min: 0, max: 5000}")) == [
        "hand.yaml:16: servos.0.calibration.zero: must be an integer, got 'x'",
        "hand.yaml:16: servos.0.calibration.max: 5000 ticks is outside the xl330-m288 tick range 0..4095",
    ]
    assert problems(BASE.replace(CAL1, "calibration: {zero: 5000, direction: 1, min: 0, max: 5000}")) == [
        "hand.yaml:16: servos.0.calibration.zero: 5000 ticks is outside the xl330-m288 tick range 0..4095",
        "hand.yaml:16: servos.0.calibration.max: 5000 ticks is outside the xl330-m288 tick range 0..4095",
    ]
    one_tick = parse_hand(
        BASE.replace(CAL1, "calibration: {zero: 2048, direction: 1, min: 2048, max: 2048}"), "h.yaml"
    )
    assert (one_tick.servos[0].calibration.min, one_tick.servos[0].calibration.max) == (2048, 2048)


def test_a_servo_with_a_problem_takes_no_part_in_the_cross_checks():
    # servo 2 would duplicate servo 1's row (a coupling problem), but its own problem leaves it out
    text = (
        BASE.replace("{index_proximal_y: 1.0}", "{index_proximal_x: 2.0}")
        .replace("offset: 0.1", "offset: 0.1\n    load_threshold: 0")
        .replace("index_intermediate_x,", "index_intermediate_x, index_proximal_y,")
        .replace("  index_proximal_y: [-0.35, 0.35]\n", "")
    )
    assert problems(text) == ["hand.yaml:22: servos.1.load_threshold: must be > 0, got 0"]


THREE_HEAD = """\
buses:
  b: {protocol: mock}
joints:
  index_proximal_x: [0.0, 1.0]
  index_proximal_y: [0.0, 1.0]
  middle_proximal_x: [0.0, 1.0]
unmapped: [palm, thumb, ring, pinky, index_intermediate_x, index_distal_x, middle_proximal_y,
           middle_intermediate_x, middle_distal_x]
servos:
"""
FIGHT = (
    "they would fight over the same motion. A joint may be shared only by a coupled group with independent "
    "rows (e.g. a differential pair)"
)


def _three(*rows: str) -> str:
    cal = "calibration: {zero: 2048, direction: 1, min: 0, max: 4095}"
    servos = "".join(
        f"  - {{id: {i}, model: xl330-m288, bus: b, joints: {row}, {cal}}}\n" for i, row in enumerate(rows, 1)
    )
    return THREE_HEAD + servos


def test_a_dependent_group_is_reported_alone_after_a_servo_of_its_own():
    text = _three(
        "{middle_proximal_x: 1}",
        "{index_proximal_x: 1, index_proximal_y: 1}",
        "{index_proximal_x: 2, index_proximal_y: 2}",
    )
    assert problems(text) == [
        "hand.yaml:12: servos.2.joints: servos 2, 3 share joints index_proximal_x, index_proximal_y but "
        f"their ratio rows are linearly dependent (rank 1 < 2 servos): {FIGHT}"
    ]


def test_a_dependent_group_of_three_is_reported_at_its_last_servo():
    text = _three(
        "{index_proximal_x: 1}", "{index_proximal_x: 1, index_proximal_y: 1}", "{index_proximal_y: 1}"
    )
    text = text.replace("  middle_proximal_x: [0.0, 1.0]\n", "").replace("ring,", "ring, middle_proximal_x,")
    assert problems(text) == [
        "hand.yaml:11: servos.2.joints: servos 1, 2, 3 share joints index_proximal_x, index_proximal_y but "
        f"their ratio rows are linearly dependent (rank 2 < 3 servos): {FIGHT}"
    ]


def test_a_joint_missing_from_a_coupled_row_counts_as_ratio_0():
    # rows [1, 1] and [0, 1]: independent
    text = _three(
        "{index_proximal_x: 1, index_proximal_y: 1}", "{index_proximal_y: 1}", "{middle_proximal_x: 1}"
    )
    assert parse_hand(text, "hand.yaml").ids == (1, 2, 3)


def test_joints_left_out_without_an_unmapped_list_are_a_file_level_problem():
    lines = problems(
        BASE.replace(
            "unmapped: [palm, thumb, middle, ring, pinky, index_intermediate_x, index_distal_x]\n", ""
        )
    )
    assert len(lines) == 1
    assert lines[0].startswith(
        "hand.yaml: joints neither mapped by a servo nor listed in 'unmapped': palm_tx, "
    )


def test_the_name_path_and_sha256_of_parsed_text():
    hand = parse_hand(BASE, "hands/h.yaml")
    assert (hand.name, hand.path) == ("test", "hands/h.yaml")
    assert hand.sha256 == hashlib.sha256(BASE.encode("utf-8")).hexdigest()
    assert parse_hand(BASE, "x.yaml", sha256="abc").sha256 == "abc"
    nameless = BASE.replace("name: test\n", "")
    assert parse_hand(nameless, "hands/my_hand.yaml").name == "my_hand"
    assert parse_hand(nameless, "").name == "hand"
    assert parse_hand(nameless, "<stdin>").name == "hand"
    assert parse_hand(nameless).name == "hand"
    with pytest.raises(HandFileError) as info:
        parse_hand(nameless.replace("max: 3200", "max: 9999"))
    assert str(info.value).startswith("<string>:15: servos.0.calibration.max: ")


def test_a_file_that_is_not_a_mapping_says_what_it_should_be():
    assert problems("- 1\n- 2\n") == [
        "hand.yaml: a hand file is a mapping with keys name, speed_limit, models, "
        "setup, buses, joints, unmapped, servos, health"
    ]


# -- setup: (top level and per servo) -------------------------------------------------------------

SETUP_REGS = (
    "operating_mode, current_limit, max_torque_limit, torque_limit, goal_current, position_p_gain, "
    "position_i_gain, position_d_gain, p_coefficient, i_coefficient, d_coefficient, return_delay_time"
)


def _setup(top: str | None = None, own: str | None = None, base: str = BASE) -> str:
    """BASE with a top-level ``setup: top`` (last line, 24 or 25) and servo 1's own ``setup: own``
    (line 18, after its load_threshold; servo 2 then starts at line 19)."""
    text = base
    if own is not None:
        text = text.replace("    load_threshold: 300\n", f"    load_threshold: 300\n    setup: {own}\n")
    if top is not None:
        text += f"setup: {top}\n"
    return text


def test_a_servos_setup_is_the_files_with_its_own_over_it():
    hand = parse_hand(
        _setup("{operating_mode: 5, position_p_gain: 600}", "{position_p_gain: 450, return_delay_time: 0}"),
        "hand.yaml",
    )
    assert list(hand.servo(1).setup.items()) == [
        ("operating_mode", 5),
        ("position_p_gain", 450),
        ("return_delay_time", 0),
    ]
    assert list(hand.servo(2).setup.items()) == [("operating_mode", 5), ("position_p_gain", 600)]
    assert dict(parse_hand(BASE, "hand.yaml").servo(1).setup) == {}
    assert dict(parse_hand(_setup(own="{position_d_gain: 16383}"), "hand.yaml").servo(1).setup) == {
        "position_d_gain": 16383
    }
    assert dict(parse_hand(_setup(own="{position_d_gain: 0}"), "hand.yaml").servo(1).setup) == {
        "position_d_gain": 0
    }


def test_setup_sections_that_are_not_register_maps():
    assert problems(_setup("[operating_mode]")) == ["hand.yaml:24: setup: must be a mapping, got list"]
    assert problems(_setup(own="5")) == ["hand.yaml:18: servos.0.setup: must be a mapping, got int"]
    assert problems(_setup("{speed: 3}")) == [
        f"hand.yaml:24: setup.speed: not a setup register; setup takes: {SETUP_REGS}"
    ]
    assert problems(_setup(own="{speed: 3, operating_mode: fast}")) == [
        f"hand.yaml:18: servos.0.setup.speed: not a setup register; setup takes: {SETUP_REGS}",
        "hand.yaml:18: servos.0.setup.operating_mode: must be an integer, got 'fast'",
    ]
    assert problems(_setup("{operating_mode: 1.0, return_delay_time: true}")) == [
        "hand.yaml:24: setup.operating_mode: must be an integer, got 1.0",
        "hand.yaml:24: setup.return_delay_time: must be an integer, got True",
    ]


def test_setup_values_the_model_does_not_take_name_the_servo_register_and_value():
    assert problems(_setup("{p_coefficient: 16}")) == [
        "hand.yaml:24: setup.p_coefficient: servo 1 (index_flex: index_proximal_x): xl330-m288 has no "
        "register p_coefficient (cannot set it to 16)",
        "hand.yaml:24: setup.p_coefficient: servo 2 (index_proximal_y): xl330-m288 has no register "
        "p_coefficient (cannot set it to 16)",
    ]
    # a register the model lacks is refused, and the next register is still checked
    assert problems(_setup("{p_coefficient: 16, operating_mode: 2}"))[:2] == [
        "hand.yaml:24: setup.p_coefficient: servo 1 (index_flex: index_proximal_x): xl330-m288 has no "
        "register p_coefficient (cannot set it to 16)",
        "hand.yaml:24: setup.operating_mode: servo 1 (index_flex: index_proximal_x): operating_mode = 2 is "
        "not a value the xl330-m288 takes (0, 1, 3, 4, 5, 16)",
    ]
    assert problems(_setup(own="{operating_mode: 256, position_p_gain: 16384, return_delay_time: 255}")) == [
        "hand.yaml:18: servos.0.setup.operating_mode: servo 1 (index_flex: index_proximal_x): "
        "operating_mode = 256 does not fit the xl330-m288's register: 256 does not fit an unsigned 8-bit "
        "register (0..255)",
        "hand.yaml:18: servos.0.setup.position_p_gain: servo 1 (index_flex: index_proximal_x): "
        "position_p_gain = 16384 is not a value the xl330-m288 takes (0..16383)",
        "hand.yaml:18: servos.0.setup.return_delay_time: servo 1 (index_flex: index_proximal_x): "
        "return_delay_time = 255 is not a value the xl330-m288 takes (0..254)",
    ]
    # a value outside the table is refused, and the next register is still checked
    assert problems(_setup(own="{operating_mode: 2, position_i_gain: -1}")) == [
        "hand.yaml:18: servos.0.setup.operating_mode: servo 1 (index_flex: index_proximal_x): "
        "operating_mode = 2 is not a value the xl330-m288 takes (0, 1, 3, 4, 5, 16)",
        "hand.yaml:18: servos.0.setup.position_i_gain: servo 1 (index_flex: index_proximal_x): "
        "position_i_gain = -1 does not fit the xl330-m288's register: -1 does not fit an unsigned 16-bit "
        "register (0..65535)",
    ]


def test_a_setup_problem_names_a_servo_by_id_and_joints_whatever_its_name():
    blank = _setup(own="{operating_mode: 2}").replace("name: index_flex", "name: ' '")
    assert problems(blank)[1] == (
        "hand.yaml:18: servos.0.setup.operating_mode: servo 1 (index_proximal_x): operating_mode = 2 is "
        "not a value the xl330-m288 takes (0, 1, 3, 4, 5, 16)"
    )
    nameless = _setup(own="{operating_mode: 2}").replace("    name: index_flex\n", "")
    assert problems(nameless) == [
        "hand.yaml:17: servos.0.setup.operating_mode: servo 1 (index_proximal_x): operating_mode = 2 is "
        "not a value the xl330-m288 takes (0, 1, 3, 4, 5, 16)"
    ]
    coupled = _setup(own="{operating_mode: 2}").replace(
        "{index_proximal_x: 1.0}", "{index_proximal_x: 1.0, index_proximal_y: 1.0}"
    )
    assert (
        "servo 1 (index_flex: index_proximal_x+index_proximal_y): operating_mode = 2" in problems(coupled)[0]
    )
    hold = _setup(own="{operating_mode: 2}").replace("joints: {index_proximal_x: 1.0}", "hold: 0.2")
    assert problems(hold)[0].startswith(
        "hand.yaml:18: servos.0.setup.operating_mode: servo 1 (index_flex: hold): operating_mode = 2 is "
    )


def test_a_servo_of_an_unknown_model_has_its_setup_map_checked_only():
    text = _setup("{operating_mode: 2}", "{speed: 1}").replace("model: xl330-m288", "model: nope", 1)
    assert problems(text) == [
        "hand.yaml:12: servos.0.model: unknown servo model 'nope'; known: " + ", ".join(MODELS),
        f"hand.yaml:18: servos.0.setup.speed: not a setup register; setup takes: {SETUP_REGS}",
        "hand.yaml:25: setup.operating_mode: servo 2 (index_proximal_y): operating_mode = 2 is not a value "
        "the xl330-m288 takes (0, 1, 3, 4, 5, 16)",
    ]


# -- uncalibrated servos, extra servos, and the cross checks ----------------------------------------


def test_an_uncalibrated_servo_has_its_models_nominal_calibration():
    hand = parse_hand(BASE.replace(f"    {CAL1}\n", ""), "hand.yaml")
    assert hand.servo(1).calibration == Calibration(2048, 1, 0, 4095, nominal=True)
    assert hand.servo(2).calibration == Calibration(2048, -1, 1700, 2400, nominal=False)
    sts = BASE.replace(f"    {CAL1}\n", "").replace(
        "model: xl330-m288\n    bus: main", "model: sts3215\n    bus: feet", 1
    )
    assert parse_hand(sts, "hand.yaml").servo(1).calibration == Calibration(
        MODELS["sts3215"].center_tick, 1, *MODELS["sts3215"].tick_range, nominal=True
    )


def test_an_uncalibrated_servo_of_an_unknown_model_is_one_problem():
    text = BASE.replace(f"    {CAL1}\n", "").replace("model: xl330-m288", "model: nope", 1)
    assert problems(text) == [
        "hand.yaml:12: servos.0.model: unknown servo model 'nope'; known: " + ", ".join(MODELS)
    ]


def test_a_model_name_is_read_in_any_case():
    hand = parse_hand(BASE.replace("model: xl330-m288", "model: XL330-M288", 1), "hand.yaml")
    assert hand.servo(1).model is MODELS["xl330-m288"]


def test_a_servo_with_two_rows_is_named_at_the_second_and_its_joints_row_is_still_checked():
    text = BASE.replace(
        "    joints: {index_proximal_y: 1.0}\n",
        "    joints: {index_proximal_y: 1.0, nope: 1}\n    follow: {index_proximal_x: 0.5}\n",
    )
    assert problems(text) == [
        "hand.yaml:21: servos.1.joints.nope: unknown joint 'nope'",
        "hand.yaml:22: servos.1.follow: a servo has one of joints, follow, hold; this one has joints too",
    ]
    text = BASE.replace(
        "    joints: {index_proximal_y: 1.0}\n", "    hold: 0.1\n    follow: {index_proximal_x: 0.5}\n"
    )
    assert problems(text) == [
        "hand.yaml:21: servos.1.hold: a servo has one of joints, follow, hold; this one has follow too"
    ]


HOLD3 = "  - id: 3\n    model: xl330-m288\n    bus: main\n    hold: {}\n"


def test_a_hold_of_exactly_pi_either_way_is_accepted_and_beyond_it_refused():
    for value in (3.141592653589793, -3.141592653589793):
        hand = parse_hand(BASE + HOLD3.format(value), "hand.yaml")
        s = hand.servo(3)
        assert (s.role, s.hold, s.offset, dict(s.joints)) == ("hold", value, 0.0, {})
    assert (hand.servo(1).role, hand.servo(1).hold) == ("joints", 0.0)
    assert problems(BASE + HOLD3.format(-3.2)) == [
        "hand.yaml:27: servos.2.hold: -3.2 rad of servo angle is outside [-π, π]"
    ]
    assert problems(BASE + HOLD3.format(3.15)) == [
        "hand.yaml:27: servos.2.hold: 3.15 rad of servo angle is outside [-π, π]"
    ]


def test_an_extra_servo_before_the_driving_ones_leaves_their_joints_mapped():
    text = BASE.replace("servos:\n", "servos:\n  - {id: 3, model: xl330-m288, bus: main, hold: 0.2}\n", 1)
    hand = parse_hand(text, "hand.yaml")
    assert hand.ids == (3, 1, 2)
    assert hand.mapped_joints == ("index_proximal_x", "index_proximal_y")
    follow = BASE.replace(
        "servos:\n", "servos:\n  - {id: 3, model: xl330-m288, bus: main, follow: {index_proximal_y: -1}}\n", 1
    )
    assert dict(parse_hand(follow, "hand.yaml").servo(3).joints) == {"index_proximal_y": -1.0}


def test_a_follower_of_a_joint_no_servo_drives_is_told_what_to_do_instead():
    text = BASE + "  - id: 3\n    model: xl330-m288\n    bus: main\n    follow: {index_distal_x: 0.5}\n"
    assert problems(text) == [
        "hand.yaml:27: servos.2.follow.index_distal_x: servo 3 (follows index_distal_x): follows "
        "index_distal_x, which no servo drives (a follower copies a joint that a servo's joints: row "
        "drives; give this servo joints: instead)"
    ]


def test_a_setup_problem_of_a_servo_without_an_id_names_it_by_its_place():
    text = _setup(own="{operating_mode: 2}").replace("  - id: 1\n    model", "  - model", 1)
    assert (
        "servos.0.setup.operating_mode: the servo at servos.0 (index_flex: index_proximal_x): "
        "operating_mode = 2 is not a value the xl330-m288 takes (0, 1, 3, 4, 5, 16)"
    ) in "\n".join(problems(text))
