"""Hands that have not been calibrated yet: ``calibration`` may be left out. The servo then has its
model's nominal values; ``dry-run`` uses them and says so, ``drive``/``replay`` on a real bus refuse
the servo by name unless ``--nominal`` (and then the joint limits still clamp every goal), and
``calibrate`` writes the whole block in."""

from __future__ import annotations

import re

import numpy as np

from bridge.buses.mock import ManualClock
from bridge.calibration import set_calibration_in_text
from bridge.cli import main
from bridge.emulator import Emulator
from bridge.handfile import load_hand, parse_hand
from bridge.jointmap import JointMap
from sim.names import JOINT_INDEX, JOINTS


def _uncalibrated_amazinghand() -> str:
    text = load_hand("amazinghand_right").text
    out = re.sub(r"^ +calibration: \{[^}]*\}\n", "", text, flags=re.M)
    assert "calibration:" not in out
    return out


def test_a_servo_without_calibration_gets_the_models_nominal_values():
    hand = parse_hand(_uncalibrated_amazinghand(), "amazinghand.yaml")
    assert [s.id for s in hand.uncalibrated] == list(range(1, 9))
    cal = hand.servo(1).calibration
    assert (cal.zero, cal.direction, cal.min, cal.max, cal.nominal) == (512, 1, 0, 1023, True)
    assert not load_hand("amazinghand_right").uncalibrated
    # the joint limits still clamp: nothing beyond them reaches the ticks
    jm = JointMap(hand)
    q = np.zeros(len(JOINTS))
    q[JOINT_INDEX["index_proximal_x"]] = 3.0  # far past its 1.57 rad
    far = jm.clamp(q)
    q[JOINT_INDEX["index_proximal_x"]] = 1.57
    assert far.goals == jm.clamp(q).goals
    assert any(e.kind == "joint" for e in far.events)


def test_calibrate_writes_a_whole_block_for_a_servo_that_had_none():
    text = _uncalibrated_amazinghand()
    new = set_calibration_in_text(text, 3, {"zero": 500, "direction": -1, "min": 250, "max": 760})
    hand = parse_hand(new, "amazinghand.yaml")
    cal = hand.servo(3).calibration
    assert (cal.zero, cal.direction, cal.min, cal.max, cal.nominal) == (500, -1, 250, 760, False)
    assert [s.id for s in hand.uncalibrated] == [1, 2, 4, 5, 6, 7, 8]
    # only one line was added, the comments kept
    assert len(new.splitlines()) == len(text.splitlines()) + 1 and "# index: servo 1" in new


def _write_hand(tmp_path) -> str:
    path = tmp_path / "amazinghand.yaml"
    path.write_text(_uncalibrated_amazinghand())
    return str(path)


def test_dry_run_uses_nominal_values_and_says_so(tmp_path, capsys):
    hand = _write_hand(tmp_path)
    assert main(["dry-run", "--hand", hand, "--log", str(tmp_path / "d.csv"), "--json"]) == 0
    err = capsys.readouterr().err
    assert "note: 8 servo(s) have no calibration" in err
    assert "servo 1 (index_a: index_proximal_x+index_proximal_y): scs0009 zero 512, ticks 0..1023" in err


def _trajectory(tmp_path, n=40):
    """A joint CSV that closes the index past its limit."""
    path = tmp_path / "traj.csv"
    q = np.zeros((n, len(JOINTS)))
    q[:, JOINT_INDEX["index_proximal_x"]] = np.linspace(0.0, 2.5, n)
    lines = [",".join(["t", *JOINTS])]
    lines += [",".join([f"{0.01 * k:.2f}", *(f"{v:.6f}" for v in row)]) for k, row in enumerate(q)]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_drive_refuses_an_uncalibrated_servo_by_name_unless_nominal(tmp_path, capsys):
    hand_path = _write_hand(tmp_path)
    traj = _trajectory(tmp_path)
    hand = load_hand(hand_path)
    with Emulator.from_hand(hand, clock=ManualClock(5.0)) as emu:
        log = tmp_path / "r.csv"
        args = ["replay", traj, "--hand", hand_path, "--port", emu.port, "--yes", "--log", str(log)]
        assert main(args) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.splitlines()) == 1
        assert "8 servo(s) have no calibration" in err and "servo 1 (index_a:" in err and "--nominal" in err
        assert not log.exists() and all(len(s.goal_writes) == 0 for s in emu.servos)
        assert main([*args, "--nominal"]) == 0
        assert "note: 8 servo(s) have no calibration" in capsys.readouterr().err
        # index flex 1.57 rad at most: servo 1 = flex + spread, 0.5 s of 1.57 rad ~ 307 ticks from 512
        top = round(512 + 1.57 / (2 * np.pi / 1228.8))
        goals = [g.value for g in emu.servo(1).goal_writes]
        assert goals and max(goals) <= top + 1 and not emu.violations


def test_a_calibration_session_writes_the_first_calibration_of_an_uncalibrated_hand(tmp_path):
    from bridge.calibrate_session import CalibrationSession
    from bridge.drive import bus_for

    text = re.sub(r"^ +calibration: \{[^}]*\}\n", "", load_hand("tendon5").text, flags=re.M)
    path = tmp_path / "tendon.yaml"
    path.write_text(text)
    hand = load_hand(path).with_mock_buses()
    assert len(hand.uncalibrated) == 5
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    (bus,) = buses.values()
    holder = {}

    def read_line() -> str:
        step = holder.setdefault("k", 0)
        holder["k"] += 1
        sampler = holder["session"].sampler
        if step == 1:  # the thumb (servo 1) through its range
            for ticks in (1300, 2900, 2100):
                bus.mock_servos[1].position = ticks
                sampler.wait_for_sweeps(sampler.sweeps + 2)
        return "y" if step == 2 else ""

    session = CalibrationSession(hand, buses, read_line=read_line, write=lambda _: None, interval_s=0.002)
    holder["session"] = session
    session.steps = session.steps[:2]  # the zero pose, then the thumb
    result = session.run()
    assert result.wrote_file
    again = load_hand(path)
    assert [s.id for s in again.uncalibrated] == [2, 3, 4, 5]  # the others were not moved
    cal = again.servo(1).calibration
    assert (cal.direction, cal.nominal) == (1, False) and cal.min > 1300 and cal.max < 2900
