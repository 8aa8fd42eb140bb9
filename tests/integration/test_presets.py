"""The shipped presets of real hobby hands -- LEAP (16 XC330-M288, Protocol 2.0, 4 Mbaud) and the
AmazingHand (8 SCS0009, right and left) -- pass ``dry-run``, ``drive`` and ``torque-off`` against the
emulator with their real firmware rules; LEAP's setup is written and verified, and its fourth thumb
servo is driven and turned off."""

from __future__ import annotations

import json

import pytest

from bridge.buses.mock import ManualClock
from bridge.cli import main
from bridge.emulator import Emulator
from bridge.handfile import load_hand
from bridge.jointmap import JointMap
from sim.infra.csvlog import read_csv_log

PRESETS = ("leap_right", "amazinghand_right", "amazinghand_left")


def test_leap_right_is_the_leap_hand():
    hand = load_hand("leap_right")
    assert hand.ids == tuple(range(16))
    assert {s.model.name for s in hand.servos} == {"xc330-m288"}
    (bus,) = hand.buses.values()
    assert (bus.protocol, bus.baud) == ("dynamixel2", 4_000_000)
    tip = hand.servo(15)
    assert tip.role == "follow" and dict(tip.joints) == {"thumb_intermediate_x": 1.0}
    for s in hand.servos:
        side = s.id in (0, 4, 8)
        assert dict(s.setup) == {
            "operating_mode": 5,
            "goal_current": 350,
            "position_p_gain": 450 if side else 600,
            "position_i_gain": 0,
            "position_d_gain": 150 if side else 200,
            "return_delay_time": 0,
        }
    assert JointMap(hand).coverage_problems() == []
    assert not hand.uncalibrated


def test_differential8_no_longer_claims_to_be_the_amazinghand():
    text = load_hand("differential8").text
    assert "AmazingHand-style" not in text and "like the AmazingHand" not in text
    assert "amazinghand_right" in text  # it points to the real preset


@pytest.mark.slow  # ~10 s each: the whole default grasp over the emulator's pty
@pytest.mark.parametrize("name", PRESETS)
def test_a_preset_drives_and_turns_off_on_the_emulator(name, tmp_path, capsys):
    hand = load_hand(name)
    assert main(["dry-run", "--hand", name, "--log", str(tmp_path / "dry.csv"), "--json"]) == 0
    capsys.readouterr()
    with Emulator.from_hand(hand, clock=ManualClock(5.0)) as emu:
        log = tmp_path / "drive.csv"
        args = ["drive", "--hand", name, "--port", emu.port, "--yes", "--log", str(log), "--json"]
        assert main(args) == 0
        summary = json.loads(capsys.readouterr().out)
        assert summary["stopped_by"] == "end" and summary["read_failures"] == 0
        assert not emu.violations
        assert not any(s.torque for s in emu.servos)
        rows = read_csv_log(log)
        for sid in hand.ids:
            assert set(rows.column(f"ok.{sid}")) == {"1"}
            if any(j.endswith("_x") for j in hand.servo(sid).joints):  # the grasp flexes; spread stays
                assert len({int(g) for g in rows.column(f"goal.{sid}")}) > 1
        if name == "leap_right":
            for s in emu.servos:
                assert s.reg("operating_mode") == 5 and s.reg("goal_current") == 350
                assert s.reg("position_p_gain") == (450 if s.id in (0, 4, 8) else 600)
                assert s.reg("return_delay_time") == 0
            assert summary["setup_writes"] == [  # position_i_gain was 0 already
                "operating_mode 3 -> 5: servos 0-15",
                "goal_current 0 -> 350: servos 0-15",
                "position_p_gain 400 -> 450: servos 0, 4, 8",
                "position_p_gain 400 -> 600: servos 1-3, 5-7, 9-15",
                "position_d_gain 0 -> 150: servos 0, 4, 8",
                "position_d_gain 0 -> 200: servos 1-3, 5-7, 9-15",
                "return_delay_time 250 -> 0: servos 0-15",
            ]
            # the follower moved with the joint it follows
            tip = [int(g) for g in rows.column("goal.15")]
            middle = [int(g) for g in rows.column("goal.14")]
            assert tip == middle
        for s in emu.servos:  # torque-off works on a bus whose torque is on
            s.set_reg("torque_enable", 1)
        assert main(["torque-off", "--hand", name, "--port", emu.port]) == 0
        assert not any(s.torque for s in emu.servos)
