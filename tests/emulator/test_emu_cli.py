"""``graspbridge emulate`` in a subprocess: a path on the first line, answers there, clean exit."""

from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

from bridge.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _start(*args: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "bridge", "emulate", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    if not sel.select(timeout=20):
        proc.kill()
        pytest.fail("emulate printed nothing within 20 s: " + proc.stderr.read())
    return proc, proc.stdout.readline().strip()


def _ping(path: str, sid: int) -> tuple[int, int, int]:
    port = PortHandler(path)
    assert port.openPort()
    try:
        return PacketHandler(2.0).ping(port, sid)
    finally:
        port.closePort()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_emulate_prints_the_path_answers_and_exits_cleanly(sig):
    proc, path = _start("--protocol", "dynamixel2", "--ids", "1-3", "--model", "xm430-w350")
    try:
        assert path.startswith("/dev/") and os.path.exists(path)
        assert _ping(path, 3) == (1020, COMM_SUCCESS, 0)
        proc.send_signal(sig)
        _out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "servos 1,2,3" in err


def test_emulate_a_hand_file():
    proc, path = _start("--hand", "sim25")
    try:
        assert _ping(path, 19) == (1200, COMM_SUCCESS, 0)
        proc.terminate()
        proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--protocol", "dynamixel2", "--faults", "drop=3"], "--faults: drop=3: rate 3 is not within 0..1"),
        (["--protocol", "dynamixel2", "--ids", "5-1"], "--ids: range '5-1' goes backwards"),
        (["--protocol", "feetech-sts", "--model", "xl330-m288"], "speaks dynamixel2, not feetech-sts"),
        ([], "give --hand FILE"),
    ],
)
def test_emulate_errors_are_one_line_and_exit_2(capsys, argv, message):
    assert main(["emulate", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("graspbridge: error: ")
