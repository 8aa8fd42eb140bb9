"""The hardware commands end to end on mock buses: dry-run (the main job), replay, drive's refusals,
torque-off, and Ctrl-C / SIGTERM in the middle of a dry-run."""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bridge.cli import main
from sim.infra.csvlog import read_csv_log
from sim.infra.paths import config_dir
from sim.names import JOINTS

ROOT = Path(__file__).resolve().parents[2]
HANDS = sorted(p.stem for p in (config_dir() / "hands").glob("*.yaml"))


def test_dry_run_with_defaults_writes_a_log_and_a_summary(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["dry-run"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^stopped_by +end$", out, re.M)
    assert re.search(r"^grasped +True$", out, re.M) and re.search(r"^lifted +True$", out, re.M)
    logs = list((tmp_path / "runs").glob("dry-run-*.csv"))
    assert len(logs) == 1
    log = read_csv_log(logs[0])
    assert log.meta["hand"]["name"] == "mock25" and len(log.meta["hand"]["sha256"]) == 64
    assert log.meta["scenario"]["name"] == "default"
    assert log.column("phase")[-1] != "stop"
    assert len(log.rows) == log.meta["rows"]


@pytest.mark.parametrize("hand", HANDS)
def test_every_shipped_hand_can_be_dry_run(hand, tmp_path):
    assert main(["dry-run", "--hand", hand, "--log", str(tmp_path / "d.csv"), "--json"]) == 0
    log = read_csv_log(tmp_path / "d.csv")
    assert log.warnings == []
    # the sidecar says how each bus read its servos (the models' facts; sync_read: auto probed them)
    reads = log.meta["reads"]
    assert set(reads) == set(log.meta["buses"]) and all(r["notes"] == [] for r in reads.values())
    expected = {"differential8": "single"}  # SCS0009: no SYNC_READ, one READ per servo
    for r in reads.values():
        assert r["sync_read"] == "auto" and r["probed"] == (r["scheme"] != "single")  # nothing to probe
        assert r["scheme"] == expected.get(hand, r["scheme"]) and r["scheme"] in ("fast", "sync", "single")
    for col in log.columns:
        if col.startswith("ok."):
            assert set(log.column(col)) == {"1"}


def test_replay_of_a_dry_run_log_on_mock(tmp_path):
    first = tmp_path / "first.csv"
    assert main(["dry-run", "--log", str(first)]) == 0
    again = tmp_path / "again.csv"
    args = ["replay", str(first), "--hand", "mock25", "--mock", "--speed", "4", "--log", str(again)]
    assert main(args) == 0
    assert len(read_csv_log(again).rows) > 0


@pytest.mark.slow  # ~7 s: simulates the whole default grasp, then replays every step of it on sim25
def test_replay_of_a_simulation_trajectory(tmp_path):
    traj = tmp_path / "traj.csv"
    assert main(["simulate", "--log", str(traj)]) == 0
    assert main(["replay", str(traj), "--hand", "sim25", "--mock", "--log", str(tmp_path / "r.csv")]) == 0


def test_a_bad_log_is_refused_before_anything_is_sent(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    header = ",".join(["t", *(f"q.{j}" for j in JOINTS)])
    zeros = ",".join(["0.0"] * len(JOINTS))
    bad.write_text(f"{header}\n0.0,{zeros}\n-1.0,{zeros}\n")
    assert main(["replay", str(bad), "--hand", "mock25", "--mock"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.csv:3: t: time goes backwards" in err


def test_a_bad_hand_file_is_one_error_per_problem(tmp_path, capsys):
    hand = tmp_path / "h.yaml"
    hand.write_text("buses: {main: {protocol: mock}}\nservos: []\n")
    assert main(["dry-run", "--hand", str(hand), "--log", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("graspbridge: error: ") and "h.yaml" in err and "Traceback" not in err


def test_drive_refuses_without_confirmation_when_not_interactive(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin", open(os.devnull))
    assert main(["drive", "--hand", "sim25", "--port", "/dev/nonexistent-graspbridge"]) == 2
    assert "pass --yes" in capsys.readouterr().err


def test_drive_on_a_missing_port_is_one_clear_error(tmp_path, capsys):
    code = main(
        [
            "drive",
            "--hand",
            "sim25",
            "--port",
            str(tmp_path / "ttyNOPE"),
            "--yes",
            "--log",
            str(tmp_path / "d.csv"),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "cannot use port" in err and "Traceback" not in err and err.count("\n") == 1


def test_torque_off_on_mock_hand(capsys):
    assert main(["torque-off", "--hand", "mock25"]) == 0
    assert "torque off on 25/25 servos" in capsys.readouterr().out


@pytest.mark.timeout(180)  # up to 90 s for the run to get under way on a loaded machine, then 30 s to stop
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_dry_run_leaves_torque_off_and_the_log_complete(tmp_path, sig):
    log = tmp_path / "sig.csv"
    proc = subprocess.Popen(
        # a minute-long plan: a run stalled by a loaded machine catches up on its slots back to back,
        # and a six-second one could finish between the test's look at the log and the signal
        [sys.executable, "-m", "bridge", "dry-run", "--realtime", "--set", "duration=60", "--log", str(log)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # wait until the trajectory is under way (a loaded machine may take a minute to start it: the
    # signal must not arrive before the run has begun, which a run never started would not log)
    deadline = time.monotonic() + 90
    while not (log.exists() and log.read_text().count("\n") > 120):
        assert time.monotonic() < deadline and proc.poll() is None, (
            "the dry-run did not get under way in 90 s"
        )
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + sig, err
    parsed = read_csv_log(log)
    assert parsed.warnings == []
    assert parsed.column("phase")[-1] == "stop"
    assert parsed.column("event")[-1] == f"stopped by {signal.Signals(sig).name}; torque off"
    assert "Traceback" not in err


def test_dry_run_closes_on_load_when_the_real_object_is_bigger(tmp_path, capsys):
    import json

    # The mock servos feel an object 3 mm larger than the simulated one: they are blocked before the
    # simulation's own contact, their load passes the threshold, and the fingers stop closing there.
    assert main(["dry-run", "--contact-margin", "0.003", "--log", str(tmp_path / "m.csv"), "--json"]) == 0
    held = json.loads(capsys.readouterr().out)["closed_on_load"]
    assert {"thumb_proximal_x", "index_proximal_x", "middle_proximal_x"} <= set(held)
    assert main(["dry-run", "--log", str(tmp_path / "n.csv"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["closed_on_load"] == {}


def test_loads_read_only_for_contact_while_closing(tmp_path, capsys):
    import json

    log = tmp_path / "c.csv"
    args = ["dry-run", "--loads", "contact", "--contact-margin", "0.003", "--log", str(log), "--json"]
    assert main(args) == 0
    assert "index_proximal_x" in json.loads(capsys.readouterr().out)["closed_on_load"]
    rows = read_csv_log(log)
    phases = rows.column("phase")
    thumb = rows.column("load.1")  # a finger servo with a load threshold
    wrist = rows.column("load.20")  # no threshold: never read
    assert all(v == "" for v, p in zip(thumb, phases, strict=True) if p != "close")
    assert any(v != "" for v, p in zip(thumb, phases, strict=True) if p == "close")
    assert set(wrist) == {""}
    assert set(rows.column("ok.20")) == {"1"}  # positions are still read every cycle
