"""`graspbridge plot` and `sweep --plot`: the pictures have their size and are not blank; a drive log's
panels name its servos as the hand file does, and show commanded and read-back joint angles made with
the hand's joint map; stale reads and events reach the servo they belong to; refusals are one line
and exit code 2."""

from __future__ import annotations

import csv
import json
import sys

import numpy as np
import pytest
from cli_helpers import one_error

from bridge.cli import main
from bridge.holds import SQUEEZE_RAD
from bridge.jointmap import JointMap
from bridge.viz import backend, plot
from bridge.viz.runlog import read_run
from bridge.viz.servos import log_hand, servo_traces
from sim.infra.csvlog import read_csv_log
from sim.names import JOINT_INDEX

Image = pytest.importorskip("PIL.Image")


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("logs")
    sim, drive = folder / "run.csv", folder / "drive.csv"
    assert main(["simulate", "--log", str(sim)]) == 0
    assert main(["dry-run", "--hand", "differential8", "--contact-margin", "0.004", "--log", str(drive)]) == 0
    return sim, drive


def image(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=float) / 255


def test_a_simulation_log_plots_one_panel_per_finger(logs, tmp_path):
    out = tmp_path / "run.png"
    assert main(["plot", str(logs[0]), "--out", str(out)]) == 0
    img = image(out)
    assert img.shape == (190 * 5 + 80, 1000, 3)
    assert img.std() > 0.05 and (img < 0.5).mean() > 0.002  # drawn lines and text, not a blank page
    fig = plot.simulation_figure(read_run(logs[0]))
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["thumb (deg)", "index (deg)", "middle (deg)", "ring (deg)", "pinky (deg)"]


def test_phase_spans_and_contact_intervals():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    assert plot.phase_spans(t, ["a", "a", "b", "b", "c"]) == [
        ("a", 0.0, 0.2),
        ("b", 0.2, 0.4),
        ("c", 0.4, 0.4),
    ]
    assert plot.intervals(np.array([0, 1, 1, 0, 1], bool), t) == [(0.1, pytest.approx(0.2)), (0.4, 0.0)]


def test_a_drive_log_plot_names_every_servo(logs, tmp_path, capsys):
    out = tmp_path / "drive.png"
    assert main(["plot", str(logs[1]), "--out", str(out)]) == 0
    assert "8 servos of hand differential8" in capsys.readouterr().out
    img = image(out)
    assert img.shape[1] == 330 * 4 + 60 and img.std() > 0.05
    run = read_run(logs[1])
    hand = log_hand(run.log)
    fig = plot.drive_figure(run, servo_traces(run.log, hand), hand.name)
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [f"{s.name} (servo {s.id})\n{' + '.join(s.joints)}" for s in hand.servos]
    assert "index_a (servo 1)" in titles[0]


def test_commanded_and_read_back_are_joint_angles_through_the_hand_map(logs):
    run = read_run(logs[1])
    hand = log_hand(run.log)
    traces = servo_traces(run.log, hand)
    jmap = JointMap(hand)
    carry = np.array(run.phase) == "carry"
    for tr in traces:
        # the goal ticks, turned back into joints, are the asked joints to within a tick's worth
        tick = jmap.rad_per_tick[jmap.index[tr.id]]
        np.testing.assert_allclose(tr.commanded[carry], tr.target[carry], atol=2 * tick)
        # and the reads follow them (a mock servo settles on its goal; a joint held by a load presses
        # SQUEEZE_RAD beyond where the object stops its servos: the pair's other servo too)
        np.testing.assert_allclose(tr.read[-1], tr.commanded[-1], atol=0.05 + SQUEEZE_RAD)
        assert not tr.stale.any()
    # the same numbers as the joint map gives for the logged ticks of one row
    row = len(run.t) // 2
    goals = {tr.id: tr.goal[row] for tr in traces}
    q = jmap.to_joints(goals)
    assert traces[0].commanded[row, 0] == pytest.approx(q[JOINT_INDEX[traces[0].joints[0]]])
    # the contact events of the run name servos 1, 3, 5 and 7, and only theirs
    named = {tr.id for tr in traces if tr.events}
    assert named == {1, 3, 5, 7}


def test_stale_reads_and_events_show_on_their_servo(logs, tmp_path, capsys):
    log = read_csv_log(logs[1])
    cols = log.columns
    stale_rows = range(300, 310)
    for k in stale_rows:
        row = log.rows[k]
        row[cols.index("ok.2")], row[cols.index("pos.2")], row[cols.index("load.2")] = "0", "", ""
    log.rows[320][cols.index("event")] = "fault: servo 2 (index_b: ...) overload"
    log.rows[330][cols.index("event")] = "stopped: end of the trajectory"
    traces = {tr.id: tr for tr in servo_traces(log, log_hand(log))}
    assert np.flatnonzero(traces[2].stale).tolist() == list(stale_rows)
    assert np.isnan(traces[2].read[300]).all() and np.isnan(traces[1].read[300]).all()  # a coupled pair
    assert 320 in [r for r, _ in traces[2].events] and 320 not in [r for r, _ in traces[4].events]
    assert all(330 in [r for r, _ in tr.events] for tr in traces.values())  # the whole hand's event
    # and the plot draws them: the same log written back, with its sidecar
    edited = tmp_path / "edited.csv"
    with open(edited, "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows([cols, *log.rows])
    (tmp_path / "edited.meta.json").write_text(json.dumps(log.meta))
    out = tmp_path / "stale.png"
    capsys.readouterr()
    assert main(["plot", str(edited), "--out", str(out)]) == 0
    assert "10 stale reads" in capsys.readouterr().out and image(out).std() > 0.05


def test_without_the_extra_the_error_says_how_to_install_it(logs, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "PIL", None)
    assert main(["plot", str(logs[0]), "--out", str(tmp_path / "p.png")]) == 2
    assert one_error(capsys).endswith("plot needs matplotlib and Pillow, the optional viz extra: "
                                      f"{backend.INSTALL_HINT}")  # fmt: skip


def test_a_drive_log_without_its_sidecar_is_one_line_and_exit_2(logs, tmp_path, capsys):
    log = tmp_path / "alone.csv"
    log.write_text(logs[1].read_text())
    assert main(["plot", str(log), "--out", str(tmp_path / "p.png")]) == 2
    assert "no hand file in the drive log's sidecar (needed to name the servos)" in one_error(capsys)
    assert not (tmp_path / "p.png").exists()
    assert main(["render", str(log), "--out", str(tmp_path / "p.png")]) == 2
    assert "no scenario in the drive log's sidecar (needed to place the hand)" in one_error(capsys)


def test_a_replay_log_plots_and_renders_with_the_default_geometry(logs, tmp_path, capsys):
    from bridge.viz.runlog import DEFAULT_GEOMETRY

    replayed = tmp_path / "replay.csv"
    assert main(["replay", str(logs[0]), "--hand", "differential8", "--mock", "--log", str(replayed)]) == 0
    capsys.readouterr()
    assert main(["plot", str(replayed), "--out", str(tmp_path / "p.png")]) == 0
    assert "8 servos of hand differential8" in capsys.readouterr().out
    assert main(["render", str(replayed), "--out", str(tmp_path / "r.png")]) == 0
    assert DEFAULT_GEOMETRY in capsys.readouterr().err
    assert image(tmp_path / "r.png").std() > 0.05


def test_an_unknown_suffix_is_refused(logs, tmp_path, capsys):
    assert main(["plot", str(logs[0]), "--out", str(tmp_path / "p.jpeg")]) == 2
    assert "--out: cannot tell the plot's format from '.jpeg'" in one_error(capsys)


# --- sweep --plot ---------------------------------------------------------------------------------


def test_a_two_axis_sweep_draws_heat_maps(tmp_path, capsys):
    out, pic = tmp_path / "s.csv", tmp_path / "s.png"
    grid = ["--grid", "object.radius=0.02,0.03", "--grid", "object.mass=0.2,5,20"]
    assert main(["sweep", *grid, "--out", str(out), "--workers", "1", "--plot", str(pic)]) == 0
    assert (
        f"wrote {pic}: pass/fail and object_rise_m over object.radius x object.mass"
        in capsys.readouterr().out
    )
    img = image(pic)
    assert img.std() > 0.05
    from bridge.commands.sweep import parse_grid
    from bridge.viz.sweepplot import as_matrix, read_sweep

    table = read_sweep(out, parse_grid([g for g in grid if g != "--grid"]), "object_rise_m")
    rise = as_matrix(table, table.metric)
    assert rise.shape == (2, 3) and rise[0, 0] > 0.1 and rise[0, 2] == 0.0  # a light ball is lifted


def test_a_one_axis_sweep_draws_a_line(tmp_path):
    out, pic = tmp_path / "s.csv", tmp_path / "s.png"
    args = ["sweep", "--grid", "object.mass=0.2,1,5", "--out", str(out), "--workers", "1"]
    assert main([*args, "--plot", str(pic), "--plot-metric", "palm_rise_m", "--json"]) == 0
    assert image(pic).shape == (480, 800, 3)


def test_a_sweep_plot_is_refused_before_anything_runs(tmp_path, capsys):
    out, pic = tmp_path / "s.csv", tmp_path / "s.png"
    three = ["--grid", "object.mass=1", "--grid", "object.radius=0.03", "--grid", "hand.lift_force=9"]
    assert main(["sweep", *three, "--out", str(out), "--plot", str(pic)]) == 2
    assert "--plot: a sweep plot needs one or two --grid axes, not 3" in one_error(capsys)
    assert main(["sweep", "--grid", "object.mass=1", "--out", str(out), "--plot", str(pic),
                 "--plot-metric", "nope"]) == 2  # fmt: skip
    assert "--plot-metric: no such metric" in one_error(capsys)
    assert not out.exists() and not pic.exists()
