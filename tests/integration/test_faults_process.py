"""``graspbridge drive`` as a separate process against the emulator in this one: signals and ports.

- SIGINT / SIGTERM mid-drive: the emulator sees torque disabled on every servo, the log is complete
  (its last row is the stop event), the exit code is 128 + the signal.
- SIGKILL: nothing can turn torque off (``graspbridge torque-off`` does it afterwards), and the log
  parses up to its last complete row.
- A port held by another process ("busy": the buses lock ports exclusively), or one that vanished
  before the start: one error line, exit 2, no traceback, and not one byte reached the servos.
- A port that vanishes mid-run: exit 3 (a hardware failure, not bad input), one line naming the port
  and saying on which servos torque could not be confirmed off, and the log ends with it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from process_helpers import wait_for_rows

from bridge.cli import main
from bridge.emulator import Emulator
from bridge.handfile import load_hand
from sim.infra.csvlog import read_csv_log

ROOT = Path(__file__).resolve().parents[2]
HAND = "tendon5"  # 5 Feetech STS3215 on one bus


def start_drive(port: str, log: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "bridge", "drive", "--hand", HAND, "--port", port, "--yes"]
    return subprocess.Popen(
        [*cmd, "--log", str(log), *extra],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_drive_turns_torque_off_and_completes_the_log(tmp_path, sig):
    log = tmp_path / "sig.csv"
    with Emulator.from_hand(load_hand(HAND)) as emu:
        proc = start_drive(emu.port, log)
        try:
            wait_for_rows(log, 40, proc)
            assert all(s.torque for s in emu.servos)  # driving, torque on
            proc.send_signal(sig)
            _, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == 128 + sig, err
        assert not any(s.torque for s in emu.servos)
        assert emu.violations == []
    assert "Traceback" not in err and f"stopped by signal {int(sig)}" in err
    parsed = read_csv_log(log)
    assert parsed.warnings == [] and len(parsed.rows) == parsed.meta["rows"] > 40
    assert parsed.meta["stopped_by"] == "signal"
    assert parsed.column("phase")[-1] == "stop"
    assert parsed.column("event")[-1] == f"stopped by {signal.Signals(sig).name}; torque off"


def test_after_sigkill_the_log_parses_and_torque_off_recovers(tmp_path, capsys):
    log = tmp_path / "killed.csv"
    with Emulator.from_hand(load_hand(HAND)) as emu:
        proc = start_drive(emu.port, log)
        try:
            wait_for_rows(log, 40, proc)
            proc.send_signal(signal.SIGKILL)
            proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
        assert proc.returncode == -signal.SIGKILL
        parsed = read_csv_log(log)  # a cut last line is dropped with a warning; anything else raises
        assert len(parsed.rows) >= 40 and len(parsed.warnings) <= 1
        assert all(len(r) == len(parsed.columns) for r in parsed.rows)
        assert all(p != "stop" for p in parsed.column("phase"))
        # nothing ran on the way out: torque is still on, until torque-off
        assert all(s.torque for s in emu.servos)
        assert main(["torque-off", "--hand", HAND, "--port", emu.port]) == 0
        assert "torque off on 5/5 servos" in capsys.readouterr().out
        assert not any(s.torque for s in emu.servos)


# another process opens the port the way the buses do (exclusive lock) and keeps it
HOLD = (
    "import serial, sys, time; port = serial.serial_for_url(sys.argv[1], exclusive=True); "
    "print('held', flush=True); time.sleep(60)"
)


def test_a_busy_port_is_one_error_and_nothing_is_sent(tmp_path, capsys):
    with Emulator.from_hand(load_hand(HAND)) as emu:
        holder = subprocess.Popen(
            [sys.executable, "-c", HOLD, emu.port], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        try:
            assert holder.stdout.readline().strip() == "held", holder.stderr.read()
            code = main(
                ["drive", "--hand", HAND, "--port", emu.port, "--yes", "--log", str(tmp_path / "b.csv")]
            )
        finally:
            holder.kill()
            holder.communicate()
        err = capsys.readouterr().err
        assert code == 2
        (line,) = err.splitlines()
        assert (
            line.startswith(f"graspbridge: error: cannot use port {emu.port}") and "another program" in line
        )
        assert emu.counters["bytes_in"] == 0 and emu.counters["packets"] == 0
        assert not any(s.writes for s in emu.servos)


def test_a_port_that_vanished_before_the_start_is_one_error(tmp_path, capsys):
    emu = Emulator.from_hand(load_hand(HAND))
    port = emu.start()
    emu.vanish()
    try:
        assert not os.path.exists(port)
        code = main(["drive", "--hand", HAND, "--port", port, "--yes", "--log", str(tmp_path / "v.csv")])
    finally:
        emu.stop()
    err = capsys.readouterr().err
    assert code == 2
    (line,) = err.splitlines()
    assert line.startswith(f"graspbridge: error: cannot use port {port}") and "Traceback" not in err
    assert emu.counters["bytes_in"] == 0


def test_a_port_that_vanishes_mid_run_stops_the_run_with_the_error_logged(tmp_path, capsys):
    log = tmp_path / "gone.csv"
    with Emulator.from_hand(load_hand(HAND), faults="vanish@300") as emu:
        args = ["drive", "--hand", HAND, "--port", emu.port, "--yes", "--log", str(log), "--rate", "1000"]
        code = main([*args, "--set", "duration=2"])
        assert emu.vanished
    err = capsys.readouterr().err
    assert code == 3
    (line,) = err.splitlines()
    hand = load_hand(HAND)
    servos = ", ".join(s.describe() for s in hand.servos)
    assert line.startswith(f"graspbridge: error: port {emu.port} went away during the run (")
    assert line.endswith(f"torque could not be confirmed off on servos {servos}")
    rows = read_csv_log(log)
    assert rows.column("phase")[-1] == "stop" and len(rows.rows) > 50
    event = rows.column("event")[-1]
    assert event.startswith(f"fault: port {emu.port} went away") and event.endswith(
        "torque off FAILED on 5 servo(s)"
    )
