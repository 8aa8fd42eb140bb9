"""Calibration against the emulator, driven in this process: scripted motion of the emulated servos
(``set_position``: a hand turning the horns, torque off) and scripted key presses (the session's
``read_line``). Checks the numbers written, the comments kept, the file still loading, the homing
offset of a Feetech servo whose travel crosses the 4095/0 seam, the refusal of a Dynamixel whose
travel does, and that Ctrl-C / the end of the input / "n" write nothing and leave torque off."""

from __future__ import annotations

import math
import shutil

import pytest

from bridge.buses.registry import create_bus
from bridge.calibrate_session import CalibrationAbortedError, CalibrationSession, plan_steps
from bridge.drive import bus_for
from bridge.emulator import Emulator
from bridge.handfile import load_hand, parse_hand
from sim.infra.paths import config_dir

RPT = 2 * math.pi / 4096  # rad per tick, XL330 / STS3215
MARGIN = 11  # ticks: 1 degree on a 4096-tick encoder


def turn(a: float, b: float):
    """Unwrapped ticks from a to b, at most 400 ticks apart (well under half a turn)."""
    n = max(1, math.ceil(abs(b - a) / 400))
    return [a + (b - a) * i / n for i in range(1, n + 1)]


class Hand:
    """Moves emulated servos like a hand turning them, making sure the session's sampler saw each
    position (it reads every servo at least twice between two moves)."""

    def __init__(self, emu: Emulator):
        self.emu = emu
        self.session: CalibrationSession | None = None
        self.where: dict[int, float] = {}  # unwrapped position of each servo, ticks

    def place(self, sid: int, ticks: float) -> None:
        self.where[sid] = ticks
        self.emu.set_position(sid, ticks % 4096)

    def move(self, sid: int, *waypoints: float) -> None:
        sampler = self.session.sampler
        for w in waypoints:
            for t in turn(self.where[sid], w):
                self.place(sid, t)
                assert sampler.wait_for_sweeps(sampler.sweeps + 2)


def keys(hand: Hand, *actions):
    """A read_line that performs ``actions[k]`` (a callable, a string to answer, or an exception to
    raise) on its k-th call."""
    calls = iter(actions)

    def read_line() -> str:
        action = next(calls)
        if isinstance(action, BaseException):
            raise action
        if isinstance(action, str):
            return action
        if action is not None:  # None: just press Enter
            action(hand)
        return ""

    return read_line


def comments(text: str) -> list[str]:
    return [line[line.index("#") :] for line in text.splitlines() if "#" in line]


# --- Feetech STS: tendon5, one servo per finger; servo 2's travel crosses the seam --------------

TENDON5_FACTS = [(-1.35, 1), (-2.42, -1), (-2.42, 1), (-2.42, -1), (-2.42, 1)]  # (offset, direction)


def check_tendon5_facts(hand) -> None:
    """The expected numbers in these tests assume tendon5's offsets and directions."""
    facts = [(s.offset, s.calibration.direction) for s in hand.servos]
    assert facts == TENDON5_FACTS, "config/hands/tendon5.yaml changed: update the expected numbers"


# The zero pose (every joint at 0) of each servo, as its encoder reads it.
ZERO_POSE = {1: 1200, 2: 300, 3: 500, 4: 2048, 5: 520}


def thumb(h):
    h.move(1, 1180, 2990, 1600)  # beyond both ends a little: 1180..2990


def index(h):
    # 300 -> 348, then down through 0 -> 4095 ... to 1196 (unwrapped -2900), back to 2000 (-2096)
    h.move(2, 348, 300, 0, -2900, -2096)


def middle(h):
    h.move(3, 480, 3700, 1000)


def ring(h):
    pass  # not moved: keeps its calibration


def pinky(h):
    h.move(5, 505, 3690, 600)


def _session_factory(hand, h, lines: list[str]):
    """``session(*actions, **kw)`` -> a CalibrationSession on ``hand``'s buses whose key presses are
    ``actions`` (played on the emulated hand ``h``) and whose output goes to ``lines``."""

    def session(*actions, **kw):
        s = CalibrationSession(
            hand,
            {b: bus_for(hand, b) for b in hand.buses},
            read_line=keys(h, *actions),
            write=lines.append,
            interval_s=0.002,
            **kw,
        )
        h.session = s
        return s

    return session


@pytest.fixture
def tendon(tmp_path):
    """A copy of tendon5 (with its comments), an emulator of it at the zero pose, and the session."""
    path = tmp_path / "tendon.yaml"
    shutil.copy(config_dir() / "hands" / "tendon5.yaml", path)
    hand = load_hand(path)
    check_tendon5_facts(hand)
    with Emulator.from_hand(hand) as emu:
        for sid, z in ZERO_POSE.items():
            emu.set_position(sid, z)
            emu.servo(sid).set_reg("goal_position", z)  # left powered, holding the pose:
            emu.servo(sid).set_reg("torque_enable", 1)  # the session turns torque off
        h = Hand(emu)
        h.where.update(ZERO_POSE)
        lines: list[str] = []
        yield path, emu, _session_factory(hand.with_port(emu.port), h, lines), lines


def test_tendon_hand_calibrated_across_the_seam(tendon):
    path, emu, session, lines = tendon
    before = path.read_text()
    steps = [None, thumb, index, middle, ring, pinky, "y"]  # zero pose, 5 fingers, confirm
    result = session(*steps).run()
    after = path.read_text()

    # servo 2: unwrapped travel -2900..348 (1196..4095 and 0..348). Centred on 2048 by a shift of
    # 2048 - (-2900 + 348 + 1) // 2 = 3324 = -772 mod 4096: readings become encoder - 772, so the
    # homing offset (reading = encoder - offset) is 772 and the travel reads 424..3672.
    # zero: the zero pose reads 300 - 772 + 4096 = 3624 at servo angle -2.42 rad (its offset) with
    # direction -1, so the tick at servo angle 0 is 3624 - 2.42 / RPT = 2046.
    assert emu.servo(2).reg("homing_offset") == 772
    assert [emu.servo(s).reg("homing_offset") for s in (1, 3, 4, 5)] == [0, 0, 0, 0]
    expected = {
        1: {"zero": round(1200 + 1.35 / RPT), "min": 1180 + MARGIN, "max": 2990 - MARGIN},
        2: {"zero": round(3624 - 2.42 / RPT), "min": 424 + MARGIN, "max": 3672 - MARGIN},
        3: {"zero": round(500 + 2.42 / RPT), "min": 480 + MARGIN, "max": 3700 - MARGIN},
        5: {"zero": round(520 + 2.42 / RPT), "min": 505 + MARGIN, "max": 3690 - MARGIN},
    }
    assert expected[2]["zero"] == 2046
    new = load_hand(path)  # the file still loads
    for sid, want in expected.items():
        c = new.servo(sid).calibration
        assert {"zero": c.zero, "min": c.min, "max": c.max} == want, sid
        assert c.direction == load_hand("tendon5").servo(sid).calibration.direction
    assert new.servo(4).calibration == load_hand("tendon5").servo(4).calibration  # not moved
    assert comments(after) == comments(before) and after.count("\n") == before.count("\n")
    assert {o.servo.id: o.status for o in result.outcomes} == {
        1: "ok",
        2: "ok",
        3: "ok",
        4: "not moved",
        5: "ok",
    }
    assert result.wrote_file and result.wrote_offsets == [2]
    assert not any(s.torque for s in emu.servos)

    # the servo now reads its travel inside the new range: the encoder's 1196 reads 424, 348 reads 3672
    bus = create_bus("feetech-sts", emu.port, 1_000_000, {2: "sts3215"}).open()
    try:
        for encoder, reading in ((1196, 424), (348, 3672), (0, 3324), (4095, 3323)):
            emu.set_position(2, encoder)
            assert bus.read_positions()[2].value == reading
    finally:
        bus.close()

    # what the user was told
    text = "\n".join(lines)
    assert "Torque is now OFF on every servo" in text
    assert "Step 3/6, index: move the index: servo 2 (index_curl: " in text
    assert "servo 2 (index_curl: " in text and "1196..4095 and 0..348 across the seam" in text
    assert "homing offset 0 -> 772 (the travel crossed the seam)" in text
    assert "servo 4 (ring_curl: " in text and "not moved" in text
    assert f"Write the new calibration of 4 servo(s) into {path} (and 1 homing offset(s)" in text
    assert lines[-1].startswith(f"Wrote {path}: servo(s) 1, 2, 3, 5.")


@pytest.mark.parametrize("when", [1, 3, 6])
def test_ctrl_c_aborts_and_writes_nothing(tendon, when):
    path, emu, session, _ = tendon
    before = path.read_bytes()
    steps = [None, thumb, index, middle, ring, pinky, "y"]
    steps[when] = KeyboardInterrupt()
    with pytest.raises(CalibrationAbortedError, match="nothing was written; torque is off") as err:
        session(*steps).run()
    assert err.value.exit_code == 130
    assert path.read_bytes() == before
    assert emu.servo(2).reg("homing_offset") == 0
    assert not any(w.address == 31 for s in emu.servos for w in s.writes)  # no homing offset sent
    assert not any(s.torque for s in emu.servos)


def test_the_end_of_the_input_or_no_writes_nothing(tendon):
    path, emu, session, lines = tendon
    before = path.read_bytes()
    with pytest.raises(CalibrationAbortedError) as err:
        session(None, thumb, EOFError()).run()
    assert err.value.exit_code == 2 and path.read_bytes() == before
    lines.clear()
    result = session(None, thumb, index, middle, ring, pinky, "n").run()
    assert not result.wrote_file and path.read_bytes() == before and result.text is not None
    assert lines[-1] == "Not written. Torque stays off."
    assert emu.servo(2).reg("homing_offset") == 0
    assert not any(s.torque for s in emu.servos)


def test_a_file_changed_during_the_session_is_not_overwritten(tendon):
    path, emu, session, _ = tendon

    def edit(h):
        thumb(h)
        path.write_text(path.read_text() + "# edited meanwhile\n")

    from bridge.errors import HandFileError

    with pytest.raises(HandFileError, match="changed on disk"):
        session(None, edit, index, middle, ring, pinky, "y").run()
    assert path.read_text().endswith("# edited meanwhile\n")
    assert emu.servo(2).reg("homing_offset") == 0  # checked before any register is written


# --- Dynamixel Protocol 2.0: five XL330 -----------------------------------------------------------

DXL5 = """\
# dxl5: index finger and middle MCP/PIP, one XL330 per joint (a test hand).
name: dxl5
buses:
  main: {protocol: dynamixel2, port: /dev/ttyUSB0, baud: 1000000}
joints:
  index_proximal_x:      [-0.3, 1.6]   # MCP
  index_intermediate_x:  [0.0, 1.9]
  index_distal_x:        [0.0, 1.4]
  middle_proximal_x:     [-0.3, 1.6]
  middle_intermediate_x: [0.0, 1.9]
unmapped: [palm, thumb, ring, pinky, index_proximal_y, middle_proximal_y, middle_distal_x]
servos:
  - id: 1
    model: xl330-m288
    bus: main
    name: index_mcp
    joints: {index_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1800, max: 3200}   # before calibration
  - id: 2
    model: xl330-m288
    bus: main
    joints: {index_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: -1, min: 700, max: 2100}
  - id: 3
    model: xl330-m288
    bus: main
    joints: {index_distal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 2000, max: 3000}
  - id: 4
    model: xl330-m288
    bus: main
    joints: {middle_proximal_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 1800, max: 3200}
  - id: 5
    model: xl330-m288
    bus: main
    joints: {middle_intermediate_x: 1.0}
    calibration: {zero: 2048, direction: 1, min: 2000, max: 3300}
"""


@pytest.fixture
def dxl(tmp_path):
    path = tmp_path / "dxl5.yaml"
    path.write_text(DXL5)
    hand = load_hand(path)
    with Emulator.from_hand(hand) as emu:
        h = Hand(emu)
        for s in hand.servos:
            h.place(s.id, 2048)
            emu.servo(s.id).set_reg("goal_position", 2048)  # left powered, holding the pose:
            emu.servo(s.id).set_reg("torque_enable", 1)  # the session turns torque off
        lines: list[str] = []
        yield path, emu, _session_factory(hand.with_port(emu.port), h, lines), lines


def test_steps_per_finger_and_per_servo():
    hand = parse_hand(DXL5, "dxl5.yaml")
    assert [(s.title, s.servo_ids) for s in plan_steps(hand)] == [
        ("zero pose", (1, 2, 3, 4, 5)),
        ("index", (1, 2, 3)),
        ("middle", (4, 5)),
    ]
    assert [s.title for s in plan_steps(hand, each="servo", zero_pose=False)] == [
        f"servo {i}" for i in range(1, 6)
    ]
    differential = plan_steps(load_hand("differential8"))
    assert [(s.title, s.servo_ids) for s in differential[1:]] == [
        ("index", (1, 2)),
        ("middle", (3, 4)),
        ("ring", (5, 6)),
        ("pinky", (7, 8)),
    ]


def test_dynamixel_per_servo_keeping_zeros_refuses_a_travel_across_the_seam(dxl):
    path, emu, session, lines = dxl
    before = path.read_text()

    def s1(h):
        h.move(1, 1700, 3300, 2100)  # MCP: -0.3..1.6 rad needs 2048-196..2048+1043 = 1852..3091

    def s2(h):
        h.move(2, 2100, 0, -300, 700)  # through 0 -> 4095 (3796): crosses the seam

    def s3(h):
        h.move(3, 2000, 3000)

    def s4(h):
        h.move(4, 2000, 2500)  # too little for the joint limits: written, flagged narrow

    def s5(h):
        h.move(5, 2030, 3400, 2048)

    result = session(s1, s2, s3, s4, s5, **{"each": "servo", "zero_pose": False, "yes": True}).run()
    status = {o.servo.id: o.status for o in result.outcomes}
    assert status == {1: "ok", 2: "seam", 3: "ok", 4: "narrow", 5: "ok"}
    new = load_hand(path)
    cal = {s.id: s.calibration for s in new.servos}
    assert (cal[1].zero, cal[1].min, cal[1].max) == (2048, 1700 + MARGIN, 3300 - MARGIN)
    assert (cal[2].zero, cal[2].min, cal[2].max) == (2048, 700, 2100)  # refused: unchanged
    assert (cal[3].zero, cal[3].min, cal[3].max) == (2048, 2000 + MARGIN, 3000 - MARGIN)
    assert (cal[4].zero, cal[4].min, cal[4].max) == (2048, 2000 + MARGIN, 2500 - MARGIN)
    assert (cal[5].zero, cal[5].min, cal[5].max) == (2048, 2030 + MARGIN, 3400 - MARGIN)
    assert all(c.direction == parse_hand(DXL5).servo(i).calibration.direction for i, c in cal.items())
    after = path.read_text()
    assert comments(after) == comments(before)
    assert "# before calibration" in after and "# MCP" in after
    text = "\n".join(lines)
    assert (
        "servo 2 (index_intermediate_x): NOT CALIBRATED: its travel crosses the encoder's 4095/0 seam" in text
    )
    assert "turn the horn on the shaft" in text
    assert (
        "servo 4 (middle_proximal_x): zero 2048 min 1800 max 3200 -> zero 2048 min 2011 max 2489  narrow"
        in text
    )
    assert "the drive will clamp those joints" in text
    assert not any(s.torque for s in emu.servos)
    assert not any(w.address == 20 for s in emu.servos for w in s.writes)  # no homing offset written


def test_dynamixel_zero_pose_gives_the_zero_ticks(dxl):
    path, _, session, lines = dxl

    def zero(h):
        for sid, z in {1: 2100, 2: 1900, 3: 2300, 4: 2000, 5: 2200}.items():
            h.move(sid, z)

    def index_finger(h):
        h.move(1, 1800, 3300, 2100)
        h.move(2, 640, 2000)
        h.move(3, 2290, 3300)

    def middle_finger(h):
        h.move(4, 1700, 3300)
        h.move(5, 2190, 3600)

    result = session(zero, index_finger, middle_finger, "yes").run()
    assert result.wrote_file and {o.status for o in result.outcomes} == {"ok"}
    cal = {s.id: s.calibration for s in load_hand(path).servos}
    # no offsets in this hand: the zero tick is the zero-pose reading itself
    assert {sid: c.zero for sid, c in cal.items()} == {1: 2100, 2: 1900, 3: 2300, 4: 2000, 5: 2200}
    assert (cal[2].min, cal[2].max) == (640 + MARGIN, 2048 - MARGIN)  # 2048: where it started
    assert (
        "  zero pose: servo 1 = 2100, servo 2 = 1900, servo 3 = 2300, servo 4 = 2000, servo 5 = 2200" in lines
    )
