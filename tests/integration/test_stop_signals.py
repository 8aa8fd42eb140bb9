"""Every signal in ``bridge.guard.STOP_SIGNALS`` ends a run the way Ctrl-C does, as a separate process
against the emulator in this one: torque off on every servo, a ``stop`` row naming the signal, exit
128 + N -- for ``drive``, ``replay``, ``dry-run`` and ``calibrate``. And a log write that fails mid-drive
(the file-size limit, as a full disk would) stops the run the safe way, keeping the rows written."""

from __future__ import annotations

import resource
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from process_helpers import wait_for_rows

from bridge.cli import main
from bridge.emulator import Emulator
from bridge.guard import STOP_SIGNALS, signal_name
from bridge.handfile import load_hand
from sim.infra.csvlog import read_csv_log
from sim.infra.paths import config_dir

ROOT = Path(__file__).resolve().parents[2]
HAND = "tendon5"


def graspbridge(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "bridge", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=kw.pop("stdin", subprocess.DEVNULL),
        text=True,
        **kw,
    )


def stop_with(proc: subprocess.Popen, sig: int) -> str:
    try:
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    return err


def check_stopped(proc, err: str, log: Path, sig: int) -> None:
    name = signal_name(sig)
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err and f"stopped by signal {sig} ({name})" in err
    parsed = read_csv_log(log)
    assert parsed.warnings == [] and len(parsed.rows) == parsed.meta["rows"]
    assert parsed.meta["stopped_by"] == "signal"
    assert parsed.column("phase")[-1] == "stop"
    assert parsed.column("event")[-1] == f"stopped by {name}; torque off"


def test_the_stop_signals_are_every_catchable_signal_that_ends_a_process():
    names = {signal_name(s) for s in STOP_SIGNALS}
    expected = {"SIGHUP", "SIGINT", "SIGQUIT", "SIGTERM", "SIGUSR1", "SIGUSR2", "SIGPIPE", "SIGALRM"}
    expected |= {"SIGVTALRM", "SIGPROF", "SIGXCPU", "SIGIO", "SIGPWR", "SIGRTMIN", "SIGRTMAX"} & set(
        signal.Signals.__members__
    )
    assert expected <= names
    never = {"SIGKILL", "SIGSTOP", "SIGCHLD", "SIGCONT", "SIGWINCH", "SIGTSTP", "SIGSEGV", "SIGBUS"}
    never |= {"SIGFPE", "SIGILL", "SIGABRT", "SIGXFSZ"}
    assert not names & never
    if hasattr(signal, "SIGRTMIN"):  # every real-time signal ends a process by default
        assert set(range(signal.SIGRTMIN, signal.SIGRTMAX + 1)) <= set(STOP_SIGNALS)


# SIGINT and SIGTERM: tests/integration/test_faults_process.py
@pytest.mark.parametrize(
    "sig",
    [signal.SIGHUP, signal.SIGQUIT, signal.SIGUSR1, signal.SIGPIPE, signal.SIGALRM, signal.SIGRTMIN + 2],
)
def test_drive_stops_safely_on_every_stop_signal(tmp_path, sig):
    log = tmp_path / "drive.csv"
    with Emulator.from_hand(load_hand(HAND)) as emu:
        proc = graspbridge("drive", "--hand", HAND, "--port", emu.port, "--yes", "--log", str(log))
        wait_for_rows(log, 30, proc)
        assert all(s.torque for s in emu.servos)
        err = stop_with(proc, sig)
        assert not any(s.torque for s in emu.servos)
        assert emu.violations == []
    check_stopped(proc, err, log, sig)


def test_replay_stops_safely_on_sighup(tmp_path):
    source = tmp_path / "source.csv"
    assert main(["dry-run", "--hand", HAND, "--log", str(source), "--json"]) == 0
    log = tmp_path / "replay.csv"
    with Emulator.from_hand(load_hand(HAND)) as emu:
        proc = graspbridge(
            "replay", str(source), "--hand", HAND, "--port", emu.port, "--yes", "--log", str(log)
        )
        wait_for_rows(log, 30, proc)
        assert all(s.torque for s in emu.servos)
        err = stop_with(proc, signal.SIGHUP)
        assert not any(s.torque for s in emu.servos)
    check_stopped(proc, err, log, signal.SIGHUP)


def test_dry_run_stops_safely_on_sigquit(tmp_path):
    log = tmp_path / "dry.csv"
    proc = graspbridge("dry-run", "--hand", HAND, "--realtime", "--log", str(log))
    wait_for_rows(log, 30, proc)
    err = stop_with(proc, signal.SIGQUIT)
    check_stopped(proc, err, log, signal.SIGQUIT)


def test_nohup_keeps_sighup_ignored(tmp_path):
    """Started with SIGHUP ignored (``nohup``), a run asked to survive a hang-up does: it goes on."""
    log = tmp_path / "nohup.csv"

    def ignore_hup():
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    proc = graspbridge(
        "dry-run",
        "--hand",
        HAND,
        "--realtime",
        "--log",
        str(log),
        "--set",
        "duration=1.5",
        preexec_fn=ignore_hup,
    )
    wait_for_rows(log, 20, proc)
    proc.send_signal(signal.SIGHUP)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert read_csv_log(log).column("phase")[-1] != "stop"


def test_calibrate_stops_on_sighup_writing_nothing(tmp_path):
    path = tmp_path / "my-tendon.yaml"
    shutil.copy(config_dir() / "hands" / "tendon5.yaml", path)
    before = path.read_bytes()
    with Emulator.from_hand(load_hand(path)) as emu:
        proc = graspbridge("calibrate", "--hand", str(path), "--port", emu.port, stdin=subprocess.PIPE)
        for line in proc.stdout:
            if "press Enter when done" in line:
                break
        err = stop_with(proc, signal.SIGHUP)
        assert proc.returncode == 128 + signal.SIGHUP, err
        assert "calibration aborted by SIGHUP: nothing was written; torque is off" in err
        assert "Traceback" not in err
        assert not any(s.torque for s in emu.servos)
    assert path.read_bytes() == before


def test_a_log_write_that_fails_mid_drive_stops_the_run_safely(tmp_path):
    """RLIMIT_FSIZE makes the log's write fail with EFBIG part-way, as a full disk does with ENOSPC."""
    log = tmp_path / "small.csv"

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, resource.RLIM_INFINITY))

    with Emulator.from_hand(load_hand(HAND)) as emu:
        proc = graspbridge(
            "drive", "--hand", HAND, "--port", emu.port, "--yes", "--log", str(log), preexec_fn=small_files
        )
        _, err = proc.communicate(timeout=60)
        assert not any(s.torque for s in emu.servos)
        assert emu.violations == []
    assert proc.returncode == 3, err
    (line,) = err.splitlines()
    assert line.startswith(f"graspbridge: error: {log}: cannot write the drive log: File too large (the ")
    assert line.endswith(
        "rows written before it are kept); the run was stopped, torque is off on every servo"
    )
    kept = int(line.split("(the ")[1].split(" rows")[0])
    parsed = read_csv_log(log)  # every row written before the failure reads back
    assert kept > 50 and len(parsed.rows) in (kept, kept - 1) and len(parsed.warnings) <= 1
