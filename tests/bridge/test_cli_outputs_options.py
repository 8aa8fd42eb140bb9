"""What a careless command line cannot do: destroy a file a user owns, write from a run that never
started, hang, or trace back. Every refusal is one line on stderr and exit code 2, before anything
moves; options say their allowed range."""

from __future__ import annotations

import json
import os
import shutil
import time

import pytest

from bridge.cli import main
from bridge.drivelog import MAX_ROW_GAP_S
from bridge.emulator import Emulator
from bridge.handfile import load_hand
from bridge.sources import MAX_REPLAY_CYCLES
from sim.infra.csvlog import read_csv_log, sidecar_path
from sim.infra.paths import config_dir

SHORT = ["--set", "duration=0.3"]


def one_error(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    (line,) = err.splitlines()
    assert line.startswith("graspbridge: error: ") or ": error: " in line
    return line


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ------------------------------------------------------------------ files a user owns


def test_an_earlier_log_is_refused_with_a_hint_and_kept(tmp_path, capsys):
    log = tmp_path / "run.csv"
    log.write_text("last week's run\n")
    assert main(["dry-run", "--log", str(log), *SHORT]) == 2
    line = one_error(capsys)
    hint = "the drive log already exists: pass --force to overwrite it, or choose another path"
    assert line == f"graspbridge: error: {log}: {hint}"
    assert log.read_text() == "last week's run\n" and not sidecar_path(log).exists()
    assert main(["dry-run", "--log", str(log), "--force", "--json", *SHORT]) == 0
    assert read_csv_log(log).rows


def test_a_log_over_the_hand_file_is_refused_even_with_force(tmp_path, capsys):
    hand = tmp_path / "h.yaml"
    shutil.copy(config_dir() / "hands" / "tendon5.yaml", hand)
    before = hand.read_bytes()
    assert main(["dry-run", "--hand", str(hand), "--log", str(hand), "--force", *SHORT]) == 2
    assert "an input of this run" in one_error(capsys)
    assert hand.read_bytes() == before


def test_replay_never_overwrites_its_own_input(tmp_path, capsys):
    src = tmp_path / "src.csv"
    assert main(["dry-run", "--hand", "tendon5", "--log", str(src), "--json", *SHORT]) == 0
    capsys.readouterr()
    before = src.read_bytes(), sidecar_path(src).read_bytes()
    for target in (src, sidecar_path(src)):
        assert main(["replay", str(src), "--hand", "tendon5", "--mock", "--log", str(target), "--force"]) == 2
        assert "an input of this run" in one_error(capsys)
    assert (src.read_bytes(), sidecar_path(src).read_bytes()) == before


def test_a_log_over_the_scenario_file_is_refused(tmp_path, capsys):
    scenario = tmp_path / "s.yaml"
    scenario.write_text("duration: 0.3\n")
    assert main(["dry-run", "--scenario", str(scenario), "--log", str(scenario), "--force"]) == 2
    assert "an input of this run" in one_error(capsys)
    assert scenario.read_text() == "duration: 0.3\n"


def test_a_run_that_never_started_writes_nothing(tmp_path, capsys):
    """A bad port: not even ``--force`` lets the refused run truncate the existing log."""
    log = tmp_path / "old.csv"
    log.write_text("precious\n")
    args = ["drive", "--hand", "tendon5", "--port", "/dev/graspbridge-none", "--yes", "--log", str(log)]
    assert main([*args, "--force"]) == 2
    assert "cannot use port /dev/graspbridge-none" in one_error(capsys)
    assert log.read_text() == "precious\n" and not sidecar_path(log).exists()
    new = tmp_path / "new.csv"
    assert main([*args[:-1], str(new)]) == 2
    assert not new.exists() and not sidecar_path(new).exists()


def test_a_servo_that_fails_its_ping_writes_no_log(tmp_path, capsys):
    hand = load_hand("tendon5")
    log = tmp_path / "ping.csv"
    with Emulator.from_hand(hand, faults="dead=3@1") as emu:
        assert main(["drive", "--hand", "tendon5", "--port", emu.port, "--yes", "--log", str(log)]) == 3
        assert not any(s.torque for s in emu.servos)
    assert "does not answer a ping" in one_error(capsys)
    assert not log.exists()


def test_two_runs_in_the_same_second_get_their_own_logs(in_tmp, capsys, monkeypatch):
    monkeypatch.setattr(time, "strftime", lambda fmt, *a: "20250101-120000")
    for _ in range(2):
        assert main(["dry-run", "--json", *SHORT]) == 0
    a, b = (json.loads(part) for part in capsys.readouterr().out.replace("}\n{", "}\0{").split("\0"))
    assert a["log"] == os.path.join("runs", "dry-run-20250101-120000.csv")
    assert b["log"] == os.path.join("runs", "dry-run-20250101-120000-2.csv")
    for s in (a, b):
        log = read_csv_log(s["log"])
        assert len(log.rows) == s["log_rows"] and log.meta["rows"] == s["log_rows"]


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("{tmp}", "is a directory"),
        ("{tmp}/nodir/x.csv", "does not exist"),
        ("/proc/x.csv", "under /proc"),
        ("/dev/full", "under /dev"),
    ],
)
def test_unusable_log_paths_are_refused_before_anything_runs(tmp_path, capsys, path, message):
    t0 = time.monotonic()
    assert main(["dry-run", "--log", path.format(tmp=tmp_path), "--force"]) == 2
    assert message in one_error(capsys)
    assert time.monotonic() - t0 < 5  # before the simulation, not after it


def test_no_runs_folder_from_a_refused_run(in_tmp, capsys):
    assert main(["dry-run", "--scenario", "no-such-scenario"]) == 2
    capsys.readouterr()
    assert not (in_tmp / "runs").exists()


def test_calibrate_checks_its_output_before_the_session(tmp_path, capsys):
    with Emulator.from_hand(load_hand("tendon5")) as emu:
        t0 = time.monotonic()
        code = main(
            [
                "calibrate",
                "--hand",
                "tendon5",
                "--port",
                emu.port,
                "--output",
                str(tmp_path / "no" / "h.yaml"),
            ]
        )
        assert code == 2 and time.monotonic() - t0 < 5
        assert emu.counters["packets"] == 0  # nothing was asked of the servos
    assert "does not exist" in one_error(capsys)


# ------------------------------------------------------------------ options, validated where parsed


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["dry-run", "--rate", "-1"], "must be a rate in (0, 1000] Hz, got -1"),
        (["dry-run", "--rate", "nan"], "must be a rate in (0, 1000] Hz, got nan"),
        (["dry-run", "--rate", "inf"], "must be a rate in (0, 1000] Hz, got inf"),
        (["dry-run", "--rate", "0"], "must be a rate in (0, 1000] Hz, got 0"),
        (["dry-run", "--rate", "1e9"], "must be a rate in (0, 1000] Hz, got 1e9"),
        (["dry-run", "--rate", "fast"], "expected a rate in (0, 1000] Hz, got 'fast'"),
        (["dry-run", "--contact-margin", "-0.1"], "must be a margin in [0, 0.1] m, got -0.1"),
        (["dry-run", "--contact-margin", "nan"], "must be a margin in [0, 0.1] m, got nan"),
        (["emulate", "--protocol", "dynamixel2", "--baud", "-1"], "--baud: must be one of 4800, 9600"),
        (
            ["scan", "--port", "loop://", "--protocol", "dynamixel2", "--ids", "0-300"],
            "IDs must be in 0..253",
        ),
        (["scan", "--port", "loop://", "--protocol", "dynamixel2", "--ids", "5-1"], "goes backwards"),
        (["scan", "--port", "loop://", "--protocol", "dynamixel2", "--ids", "x"], "is not an ID"),
        (
            ["scan", "--port", "loop://", "--protocol", "dynamixel2", "--baud", "-5"],
            "must be a baud rate in [1,",
        ),
        (["calibrate", "--hand", "tendon5", "--margin", "1000"], "must be a margin in [0, 20] degrees"),
        (["calibrate", "--hand", "tendon5", "--margin", "-1"], "must be a margin in [0, 20] degrees"),
        (["replay", "x.csv", "--hand", "tendon5", "--speed", "0"], "must be a speed factor in (0, 1000]"),
    ],
)
def test_bad_options_are_refused_with_their_range(capsys, args, message):
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_scan_ids_outside_the_protocol_are_refused_before_the_port_opens(capsys):
    assert (
        main(["scan", "--port", "/dev/graspbridge-none", "--protocol", "dynamixel2", "--ids", "250-253"]) == 2
    )
    assert one_error(capsys) == "graspbridge: error: --ids: dynamixel2 servo IDs are 0..252; 253 is outside"


# ------------------------------------------------------------------ replay


@pytest.fixture
def drive_log(tmp_path, capsys):
    log = tmp_path / "d.csv"
    assert main(["dry-run", "--hand", "tendon5", "--log", str(log), "--json", *SHORT]) == 0
    capsys.readouterr()
    return log


def edit_log(src, dst, fn) -> None:
    lines = src.read_text().splitlines(keepends=True)
    dst.write_text("".join(fn(lines)))


def test_replay_mock_runs_in_virtual_time(tmp_path, drive_log, capsys, monkeypatch):
    slow = tmp_path / "slow.csv"  # 60 s of trajectory: the same rows, spread out in t

    def stretch(lines):
        head, rows = lines[0], lines[1:]
        out = [head]
        for k, row in enumerate(rows):
            out.append(f"{k * 0.5!r}," + row.split(",", 1)[1])
        return out

    edit_log(drive_log, slow, stretch)
    duration = (len(slow.read_text().splitlines()) - 2) * 0.5
    args = ["replay", str(slow), "--hand", "tendon5", "--mock", "--rate", "100", "--json"]
    from bridge import drive

    sleeps = []  # how each driver made waits: a replay paced in real time gets time.sleep
    made = drive.Driver.__init__

    def spy(self, *a, **kw):
        made(self, *a, **kw)
        sleeps.append(self.sleep)

    monkeypatch.setattr(drive.Driver, "__init__", spy)
    assert main([*args, "--log", str(tmp_path / "r.csv")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["stopped_by"] == "end" and summary["cycles"] >= 100 * duration > 1000
    assert sleeps and all(s is not time.sleep for s in sleeps)  # virtual time, not the wall clock


def test_replay_refuses_a_big_time_jump_at_once(tmp_path, drive_log, capsys):
    jump = tmp_path / "jump.csv"
    edit_log(drive_log, jump, lambda lines: [*lines[:-1], "1000000.0," + lines[-1].split(",", 1)[1]])
    t0 = time.monotonic()
    assert main(["replay", str(jump), "--hand", "tendon5", "--mock", "--log", str(tmp_path / "r.csv")]) == 2
    assert time.monotonic() - t0 < 5
    line = one_error(capsys)
    assert f"jump.csv:{len(jump.read_text().splitlines())}: t: time jumps by" in line
    assert f"at most {MAX_ROW_GAP_S:g} s between rows" in line


def test_replay_refuses_a_replay_too_long_to_run(tmp_path, drive_log, capsys):
    args = ["replay", str(drive_log), "--hand", "tendon5", "--mock", "--log", str(tmp_path / "r.csv")]
    assert main([*args, "--speed", "1e-6"]) == 2
    assert f"the most is {MAX_REPLAY_CYCLES}" in one_error(capsys)


def test_replay_of_an_interrupted_drive_skips_its_stop_row(tmp_path, drive_log, capsys):
    stopped = tmp_path / "stopped.csv"

    def add_stop(lines):
        cells = lines[-1].rstrip("\n").split(",")
        n = len(cells)
        stop = [
            cells[0],
            "stop",
            *(["nan"] * 25),
            *([""] * (n - 30)),
            "0.0",
            "0.0",
            "stopped by SIGINT; torque off",
        ]
        return [*lines, ",".join(stop) + "\n"]

    edit_log(drive_log, stopped, add_stop)
    args = ["replay", str(stopped), "--hand", "tendon5", "--mock", "--log", str(tmp_path / "r.csv"), "--json"]
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["stopped_by"] == "end"


def test_replay_refuses_a_duplicated_column_and_accepts_a_bom(tmp_path, drive_log, capsys):
    dup = tmp_path / "dup.csv"
    edit_log(
        drive_log,
        dup,
        lambda lines: [lines[0].replace("q.index_proximal_y", "q.index_proximal_x"), *lines[1:]],
    )
    assert main(["replay", str(dup), "--hand", "tendon5", "--mock", "--log", str(tmp_path / "r1.csv")]) == 2
    assert "column 'q.index_proximal_x' appears more than once" in one_error(capsys)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + drive_log.read_bytes())
    assert (
        main(["replay", str(bom), "--hand", "tendon5", "--mock", "--log", str(tmp_path / "r2.csv"), "--json"])
        == 0
    )


def test_replay_warns_on_stderr_about_a_cut_last_row(tmp_path, drive_log, capsys):
    cut = tmp_path / "cut.csv"
    cut.write_text(drive_log.read_text()[:-40])
    assert (
        main(["replay", str(cut), "--hand", "tendon5", "--mock", "--log", str(tmp_path / "r.csv"), "--json"])
        == 0
    )
    out, err = capsys.readouterr()
    assert "last row is incomplete" in err and "last row is incomplete" not in out
    json.loads(out)


# ------------------------------------------------------------------ smaller ones


def test_torque_off_errors_go_to_stderr(capsys):
    assert main(["torque-off", "--hand", "tendon5", "--port", "loop://"]) == 3
    out, err = capsys.readouterr()
    assert out == "torque off on 0/5 servos\n"
    assert len(err.splitlines()) == 5 and all(
        line.startswith("graspbridge: error: servo ") for line in err.splitlines()
    )


def test_a_loopback_port_says_an_echo_came_back(tmp_path, capsys):
    log = tmp_path / "loop.csv"
    assert main(["drive", "--hand", "tendon5", "--port", "loop://", "--yes", "--log", str(log)]) == 2
    line = one_error(capsys)
    assert line.startswith("graspbridge: error: port loop://: an echo came back")
    assert "half-duplex adapter without echo suppression" in line and "model number" not in line
    assert not log.exists()
