"""``graspbridge calibrate`` as a separate process, its stdin piped, against the emulator in this
process: the test reads the prompts, turns the emulated servos (holding each position long enough for
the command's sampler to see it), and presses Enter by writing a newline. Also: Ctrl-C (SIGINT) at a
prompt writes nothing, and a shipped hand given by name is not overwritten."""

from __future__ import annotations

import math
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from bridge.cli import main
from bridge.emulator import Emulator
from bridge.handfile import load_hand
from sim.infra.paths import config_dir

ROOT = Path(__file__).resolve().parents[2]
RPT = 2 * math.pi / 4096
MARGIN = 11  # ticks: 1 degree

# Encoder readings: the zero pose, then the travel of each finger (unwrapped ticks; servo 2's goes
# down through 0 -> 4095). Each list starts at the zero pose.
ZERO = {1: 1200, 2: 300, 3: 500, 4: 2048, 5: 520}
TRAVEL = {
    "thumb": {1: [1200, 1180, 2990, 1600]},
    "index": {2: [300, 348, 0, -2900, -2096]},
    "middle": {3: [500, 480, 3700, 1000]},
    "ring": {4: [2048, 1500, 3000, 2100]},
    "pinky": {5: [520, 505, 3690, 600]},
}


def turn(emu: Emulator, sid: int, waypoints: list[float]) -> None:
    """Turn a servo through ``waypoints`` (unwrapped ticks) in steps of at most 300 ticks, holding
    each waypoint, the way a hand would (slowly enough for a 50 Hz sampler to see every step)."""
    at = waypoints[0]
    for w in waypoints[1:]:
        n = max(1, math.ceil(abs(w - at) / 300))
        for i in range(1, n + 1):
            emu.set_position(sid, (at + (w - at) * i / n) % 4096)
            time.sleep(0.04)
        time.sleep(0.15)
        at = w


def start(hand_path: Path, port: str, *extra: str, within_s: float = 90.0) -> subprocess.Popen:
    """``graspbridge calibrate`` as a child talking through pipes. A watchdog kills it after
    ``within_s``: a test blocked reading its output (a prompt that never comes) then sees the output
    end and fails on the child's exit code, instead of hanging where no per-test timeout reaches."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "bridge", "calibrate", "--hand", str(hand_path), "--port", port, *extra],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        bufsize=1,
    )
    watchdog = threading.Timer(within_s, proc.kill)
    watchdog.daemon = True
    watchdog.start()
    return proc


TENDON5_FACTS = [(-1.35, 1), (-2.42, -1), (-2.42, 1), (-2.42, -1), (-2.42, 1)]  # (offset, direction)


def check_tendon5_facts(hand) -> None:
    """The expected numbers in these tests assume tendon5's offsets and directions."""
    facts = [(s.offset, s.calibration.direction) for s in hand.servos]
    assert facts == TENDON5_FACTS, "config/hands/tendon5.yaml changed: update the expected numbers"


def emulator_at_zero(hand) -> Emulator:
    check_tendon5_facts(hand)
    emu = Emulator.from_hand(hand)
    emu.start()
    for sid, z in ZERO.items():
        emu.set_position(sid, z)
        emu.servo(sid).set_reg("goal_position", z)
        emu.servo(sid).set_reg("torque_enable", 1)
    return emu


@pytest.mark.slow  # ~6 s: the servos are turned at a human pace, for the command's own sampler
def test_calibrate_over_a_pipe_writes_the_hand_file(tmp_path):
    path = tmp_path / "my-tendon.yaml"
    shutil.copy(config_dir() / "hands" / "tendon5.yaml", path)
    before = path.read_text()
    emu = emulator_at_zero(load_hand(path))
    try:
        proc = start(path, emu.port)
        out: list[str] = []
        step = None
        deadline = time.monotonic() + 60
        for line in proc.stdout:
            out.append(line.rstrip("\n"))
            assert time.monotonic() < deadline, out
            m = re.match(r"Step \d+/\d+, ([a-z ]+):", line)
            if m:
                step = m.group(1)
            elif "press Enter when done" in line:
                for sid, waypoints in TRAVEL.get(step, {}).items():
                    turn(emu, sid, waypoints)
                proc.stdin.write("\n")
                proc.stdin.flush()
            elif line.rstrip().endswith("[y/N]"):
                proc.stdin.write("y\n")
                proc.stdin.flush()
        proc.wait(timeout=30)
        err = proc.stderr.read()
        assert proc.returncode == 0, "\n".join(out) + err
        assert not any(s.torque for s in emu.servos)
        assert emu.servo(2).reg("homing_offset") == 772  # the seam moved (see test_calibrate_session)
    finally:
        emu.stop()
    cal = {s.id: s.calibration for s in load_hand(path).servos}
    assert (cal[1].zero, cal[1].min, cal[1].max) == (round(1200 + 1.35 / RPT), 1180 + MARGIN, 2990 - MARGIN)
    assert (cal[2].zero, cal[2].min, cal[2].max) == (2046, 424 + MARGIN, 3672 - MARGIN)
    assert (cal[4].zero, cal[4].min, cal[4].max) == (round(2048 - 2.42 / RPT), 1500 + MARGIN, 3000 - MARGIN)
    after = path.read_text()
    assert [ln for ln in after.splitlines() if ln.lstrip().startswith("#")] == [
        ln for ln in before.splitlines() if ln.lstrip().startswith("#")
    ]
    assert out[-1].startswith(f"Wrote {path}: servo(s) 1, 2, 3, 4, 5.")
    assert not list(tmp_path.glob(".*.tmp"))  # the temporary file was renamed into place


def test_ctrl_c_at_a_prompt_writes_nothing(tmp_path):
    path = tmp_path / "my-tendon.yaml"
    shutil.copy(config_dir() / "hands" / "tendon5.yaml", path)
    before = path.read_bytes()
    emu = emulator_at_zero(load_hand(path))
    try:
        proc = start(path, emu.port)
        prompts = 0
        for line in proc.stdout:
            if "press Enter when done" in line:
                prompts += 1
                if prompts == 1:
                    proc.stdin.write("\n")
                    proc.stdin.flush()
                else:  # waiting for Enter at the thumb step, after moving it
                    turn(emu, 1, TRAVEL["thumb"][1])
                    proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
        err = proc.stderr.read()
        assert proc.returncode == 130, err
        assert "calibration aborted by Ctrl-C: nothing was written; torque is off" in err
        assert "Traceback" not in err
        assert not any(s.torque for s in emu.servos)
        assert not any(w.address == 31 for s in emu.servos for w in s.writes)
    finally:
        emu.stop()
    assert path.read_bytes() == before


def test_a_shipped_hand_is_never_overwritten(tmp_path, capsys, monkeypatch):
    with Emulator.from_hand(load_hand("tendon5")) as emu:
        assert main(["calibrate", "--hand", "tendon5", "--port", emu.port]) == 2
        err = capsys.readouterr().err
        assert "tendon5 is a shipped example: copy it" in err and err.count("\n") == 1
        assert emu.counters["packets"] == 0  # refused before anything was sent

        # with --output it runs; nobody moves anything, so there is nothing to write
        import io

        monkeypatch.setattr("sys.stdin", io.StringIO("\n" * 6))
        out = tmp_path / "out.yaml"
        args = ["calibrate", "--hand", "tendon5", "--port", emu.port, "--output", str(out), "--yes"]
        assert main(args) == 0
        assert "Nothing to write" in capsys.readouterr().out and not out.exists()
        # the input ending early aborts (exit 2)
        monkeypatch.setattr("sys.stdin", io.StringIO("\n"))
        assert main(args) == 2
        assert "the input ended" in capsys.readouterr().err
