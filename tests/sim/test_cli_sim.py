"""`graspbridge simulate` and `sweep` end to end: table, JSON, trajectory log, sweep CSV, bad input."""

import csv
import itertools
import json

import pytest

from bridge.cli import main
from sim.infra.csvlog import read_csv_log
from sim.names import JOINTS, PARTICLES
from sim.trajectory import COLUMNS


def test_simulate_json_reports_the_five_questions(capsys):
    assert main(["simulate", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    m = out["metrics"]
    for key in (
        "aim_error_deg",
        "palm_speed_after_contact_m_s",
        "max_penetration_m",
        "fingers_in_contact",
        "joints_at_limit",
        "pass_through",
        "drift_m",
        "object_rise_m",
        "palm_rise_m",
        "grasped",
        "expected",
        "outcome",
    ):
        assert key in m
    assert m["expected"] == m["outcome"] == "lifted" and m["passed"]  # 12 N lifts the 0.5 kg ball
    assert out["scenario"]["name"] == "default"


def test_simulate_table(capsys):
    assert main(["simulate", "--scenario", "heavy_object"]) == 0
    out = capsys.readouterr().out
    assert "scenario: heavy_object" in out and "aim error" in out


def test_trajectory_log_has_a_row_per_step_and_a_sidecar(tmp_path):
    path = tmp_path / "traj.csv"
    assert main(["simulate", "--log", str(path), "--set", "duration=1.0"]) == 0
    log = read_csv_log(path)
    assert log.columns == list(COLUMNS)
    assert log.columns[:2] == ["t", "phase"] and log.columns[2:27] == list(JOINTS)
    assert f"{PARTICLES[-1]}.z" in log.columns and "palm.contact" in log.columns
    assert len(log.rows) == 100
    assert log.meta["dt"] == 0.01 and log.meta["gravity"] is True
    assert log.meta["particles"]["object"]["radius"] == 0.04
    assert set(log.meta["particles"]) == set(PARTICLES)
    t = log.floats("t")
    assert all(b > a for a, b in itertools.pairwise(t))


def test_sweep_writes_one_row_per_combination_and_keeps_going_past_invalid_ones(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    code = main(
        [
            "sweep",
            "--grid",
            "object.radius=0.03,0.05",
            "--grid",
            "object.mass=0.5,2",
            "--set",
            "duration=3",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 4
    assert [r["object.radius"] for r in rows] == ["0.03", "0.03", "0.05", "0.05"]
    bad = [r for r in rows if r["error"]]
    assert len(bad) == 2 and all("below the ground" in r["error"] for r in bad)
    text = capsys.readouterr().out
    assert "scenarios pass" in text and "not run" in text


def test_sweep_of_vectors(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert (
        main(
            [
                "sweep",
                "--grid",
                "object.position=[0,0.04,0.3],[0.05,0.04,0.3]",
                "--set",
                "duration=3",
                "--out",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["scenarios"] == 2


def test_bad_input_is_exit_2_with_one_line(capsys):
    assert main(["simulate", "--set", "object.mass=-1"]) == 2
    err = capsys.readouterr().err
    assert err == "graspbridge: error: --set: object.mass: must be > 0, got -1.0\n"
    assert main(["sweep", "--grid", "object.mass"]) == 2
    assert "--grid" in capsys.readouterr().err


def test_the_first_compile_is_announced_on_stderr(capsys, monkeypatch):
    from sim import run

    monkeypatch.setattr(run, "needs_compile", lambda motion=False, sensed=False: True)
    assert main(["simulate", "--json"]) == 0
    captured = capsys.readouterr()
    assert "compiling the simulation (first run" in captured.err and "compiled in" in captured.err
    assert json.loads(captured.out)["metrics"]["passed"]  # stdout stays pure JSON
    monkeypatch.setattr(run, "needs_compile", lambda motion=False, sensed=False: motion)  # only the recording's loop
    assert main(["simulate", "--json"]) == 0
    assert capsys.readouterr().err == ""
    assert main(["simulate", "--json", "--motion", "grasp_joints.csv"]) == 0
    assert "compiling the simulation with a recording" in capsys.readouterr().err


def test_needs_compile_tells_the_recording_s_run_loop_from_the_planner_s(monkeypatch):
    """The run loop is compiled apart for batches with a recording (its motion argument an array,
    not None) and for a simulation that takes a physical hand's input (its last argument a Sensed);
    the other entry points are compiled in this session."""
    from numba import types

    from sim import run

    rec, sensed = types.float64[:, :, ::1], types.float64[:, ::1]  # (the type of the input: any not None)
    planner, recording = (types.none, types.none), (rec, types.none)
    driving, driving_recording = (types.none, sensed), (rec, sensed)
    for compiled, expected in [
        ([], (True, True, True, True)),
        ([planner], (False, True, True, True)),
        ([planner, recording], (False, False, True, True)),
        ([driving], (True, True, False, True)),
        ([driving_recording, planner], (False, True, True, False)),
    ]:
        monkeypatch.setattr(run, "_run_signatures", lambda compiled=compiled: compiled)
        kinds = [run.needs_compile(m, z) for z in (False, True) for m in (False, True)]
        assert tuple(kinds) == expected, compiled


@pytest.mark.parametrize(
    "overrides",
    [
        ["hand.lift_force=1e12"],  # the object would be thrown 2.7e8 m up
        ["ground=paper", "ground_spring.k=1e9", "object.mass=0.01"],  # the spring explodes
    ],
)
def test_a_run_that_leaves_physics_never_passes_and_exits_2(capsys, overrides):
    argv = ["simulate", "--json"]
    for kv in overrides:
        argv += ["--set", kv]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "diverged at step" in captured.err and captured.err.count("\n") == 1
    assert json.loads(captured.out)["metrics"]["passed"] is False


def test_a_step_too_large_for_the_controllers_is_refused(capsys):
    assert main(["simulate", "--set", "dt=0.2"]) == 2
    err = capsys.readouterr().err
    assert "dt" in err and "at most 0.05" in err and err.count("\n") == 1
