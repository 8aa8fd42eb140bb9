"""Servo health over the emulator (issue 12): temperature and input voltage are read every
``health.every`` cycles, logged as ``temp.<id>`` / ``volt.<id>``, and a servo that heats past
``health.max_temperature`` or leaves the voltage window stops the run the safe way (exit 3, the servo
and its joints named, torque off), or warns once with ``--on-fault warn``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bridge.cli import main
from bridge.emulator import Emulator
from bridge.handfile import parse_hand
from sim.infra.csvlog import read_csv_log

DXL5 = (Path(__file__).parent / "dxl5.yaml").read_text()


def _hand(tmp_path, health: str) -> tuple[str, object]:
    path = tmp_path / "dxl5.yaml"
    path.write_text(DXL5 + f"health: {health}\n")
    return str(path), parse_hand(path.read_text(), str(path))


def _drive(hand: str, port: str, log, *extra: str) -> int:
    args = ["drive", "--hand", hand, "--port", port, "--yes", "--log", str(log), "--rate", "1000"]
    return main([*args, "--set", "duration=2", *extra])


def test_health_is_read_every_n_cycles_and_logged(tmp_path):
    hand_arg, hand = _hand(tmp_path, "{every: 10}")
    log = tmp_path / "h.csv"
    with Emulator.from_hand(hand) as emu:
        emu.servo(3).set_reg("present_temperature", 41)
        assert _drive(hand_arg, emu.port, log, "--set", "duration=0.3") == 0
    rows = read_csv_log(log)
    traj = [i for i, p in enumerate(rows.column("phase")) if p not in ("ramp", "stop")]
    temps = [rows.column("temp.3")[i] for i in traj]
    volts = [rows.column("volt.1")[i] for i in traj]
    read = [k for k, v in enumerate(temps) if v != ""]
    assert read and all((k + 1) % 10 == 0 for k in read) and len(read) == len(traj) // 10
    assert {temps[k] for k in read} == {"41"}
    assert {volts[k] for k in read} == {"5.0"}  # the XL330's power-on 5.0 V (0.1 V units)


def test_a_servo_that_heats_past_max_temperature_stops_the_run_naming_it(tmp_path, capsys):
    hand_arg, hand = _hand(tmp_path, "{every: 10, max_temperature: 51}")
    log = tmp_path / "heat.csv"
    # the heat-up starts after the start-up's packets; 1 °C takes 0.05 s, the run lasts a few seconds
    with Emulator.from_hand(hand, faults="heat=4@120") as emu:
        emu.servo(4).set_reg("present_temperature", 50)
        code = _drive(hand_arg, emu.port, log, "--set", "duration=20")
        err = capsys.readouterr().err
        assert not any(s.torque for s in emu.servos)
        assert emu.violations == []
    assert code == 3
    (line,) = err.splitlines()
    assert line.startswith("graspbridge: error: servo 4 (middle_proximal_x)")
    assert "temperature" in line and "> health.max_temperature 51 °C" in line
    rows = read_csv_log(log)
    assert rows.column("phase")[-1] == "stop" and rows.column("event")[-1].endswith("; torque off")
    logged = [int(v) for v in rows.column("temp.4") if v != ""]
    assert logged[0] == 50 and all(v <= 51 for v in logged)  # it rose; the read past the limit stopped it
    assert int(line.split("temperature ")[1].split(" ")[0]) > 51


@pytest.mark.parametrize(
    ("window", "volts", "message"),
    [
        ("{min_voltage: 6.0}", (70, 50), "5.0 V < health.min_voltage 6 V"),
        ("{max_voltage: 4.5}", (40, 50), "5.0 V > health.max_voltage 4.5 V"),
    ],
)
def test_leaving_the_voltage_window_stops_the_run(tmp_path, capsys, window, volts, message):
    hand_arg, hand = _hand(tmp_path, window)
    log = tmp_path / "v.csv"
    with Emulator.from_hand(hand) as emu:
        for s in emu.servos:  # 0.1 V units: every servo inside the window but servo 2
            s.set_reg("present_input_voltage", volts[1] if s.id == 2 else volts[0])
        code = _drive(hand_arg, emu.port, log)
        err = capsys.readouterr().err
        assert not any(s.torque for s in emu.servos)
    assert code == 3 and message in err
    assert err.startswith("graspbridge: error: servo 2 (index_intermediate_x)")


def test_on_fault_warn_warns_once_per_servo_and_goes_on(tmp_path, capsys):
    hand_arg, hand = _hand(tmp_path, "{every: 10, max_temperature: 45}")
    log = tmp_path / "w.csv"
    with Emulator.from_hand(hand) as emu:
        emu.servo(5).set_reg("present_temperature", 50)
        code = _drive(hand_arg, emu.port, log, "--set", "duration=0.5", "--on-fault", "warn", "--json")
        out = capsys.readouterr().out
    assert code == 0
    (warning,) = json.loads(out)["warnings"]
    assert warning.startswith("servo 5 (middle_intermediate_x)")
    assert "50 °C > health.max_temperature 45" in warning
    events = [e for e in read_csv_log(log).column("event") if "max_temperature" in e]
    assert len(events) == 1


def test_lost_health_reads_are_logged_empty_and_do_not_stop_the_run(tmp_path, capsys):
    """A link that drops a fifth of the replies: health reads that fail after their retries are
    logged empty (the value is the emulator's 30 °C whenever one is logged), and the run goes on.
    (That a failed reading is never judged is tested on ``bridge.health.problems`` directly.)"""
    hand_arg, hand = _hand(tmp_path, "{every: 5, max_temperature: 45}")
    log = tmp_path / "f.csv"
    with Emulator.from_hand(hand, faults="drop=0.2,seed=3") as emu:
        code = _drive(hand_arg, emu.port, log, "--set", "duration=0.3", "--on-fault", "warn", "--json")
        capsys.readouterr()
    assert code == 0
    rows = read_csv_log(log)
    temps = rows.column("temp.2")
    assert all(v in ("", "30") for v in temps) and "30" in temps
