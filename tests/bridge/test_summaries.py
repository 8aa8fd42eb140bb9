"""Honest summaries: the contacts the physical hand cannot make are named apart from those it makes,
whether the grasp held is judged on the hand's own contacts, and the log counts every limit clamp
(speed included) that the summary's limit_events adds up."""

import json

from bridge.cli import main
from bridge.grasp_report import makeable
from bridge.handfile import load_hand
from sim.infra.csvlog import read_csv_log
from sim.names import HAND_PARTICLES


def test_a_hand_without_a_thumb_makes_no_thumb_contact():
    can = dict(zip(HAND_PARTICLES, makeable(load_hand("differential8")), strict=True))
    assert can["palm"] and can["index_proximal"]
    assert not can["thumb_proximal"] and not can["thumb_intermediate"]
    # a servo pair flexes only the proximal joint: the outer phalanges move with it, so they touch
    assert can["index_distal"]
    assert all(makeable(load_hand("mock25")))
    amazing = dict(zip(HAND_PARTICLES, makeable(load_hand("amazinghand_right")), strict=True))
    assert not amazing["pinky_distal"] and amazing["thumb_intermediate"]


def _dry_run(tmp_path, capsys, *args):
    log = tmp_path / "d.csv"
    assert main(["dry-run", *args, "--log", str(log), "--json"]) == 0
    return json.loads(capsys.readouterr().out), read_csv_log(log)


def test_the_summary_names_simulated_only_contacts_and_judges_the_hand_s_own(tmp_path, capsys):
    summary, _log = _dry_run(tmp_path, capsys, "--hand", "differential8")
    sim_only = set(summary["simulated_only_contacts"])
    assert {"thumb_proximal", "thumb_intermediate"} & sim_only  # the simulation's thumb touched
    assert not sim_only & set(summary["hand_contacts"])
    assert "thumb_proximal" not in summary["hand_contacts"]
    assert summary["held_by_the_hand"] is True  # the palm and the fingers hold it
    (tmp_path / "full").mkdir()
    full, _ = _dry_run(tmp_path / "full", capsys, "--hand", "mock25")
    assert full["simulated_only_contacts"] == [] and full["held_by_the_hand"] is True


def test_every_limit_clamp_is_counted_in_the_log(tmp_path, capsys):
    summary, log = _dry_run(tmp_path, capsys, "--hand", "tendon5")
    counts = [int(v) for v in log.column("limits")]
    assert summary["limit_events"] > 0 and sum(counts) == summary["limit_events"]


def test_a_dry_run_pinches_a_small_ball_and_says_so_in_the_summary_and_the_sidecar(tmp_path, capsys):
    summary, _log = _dry_run(tmp_path, capsys, "--hand", "mock25", "--scenario", "pinch_small")
    assert summary["grasp"] == "pinch" and summary["lifted"] and summary["simulation_passed"]
    assert {"thumb_intermediate", "index_distal"} <= set(summary["hand_contacts"])
    assert "palm" not in summary["hand_contacts"] and summary["held_by_the_hand"] is True
    meta = json.loads((tmp_path / "d.meta.json").read_text())
    assert meta["grasp"] == "pinch" and meta["grasp_mode"] == "auto" and 0.01 < meta["pinch_below_m"] < 0.015
