"""Landmark recordings (sim.motion.landmark_files) and a recording as joints on the simulation step
(sim.motion.captured): written as a user's MediaPipe script would, read back, checked."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim.geometry import load_geometry
from sim.infra.errors import ConfigError
from sim.kinematics import FINGER_Q0
from sim.motion.captured import joints_from_landmarks
from sim.motion.landmark_files import CSV_COLUMNS, read_landmarks
from sim.motion.synthetic import landmarks_from_q, scaled_hand

GEOMETRY = load_geometry("human_right")
RATE = 30.0


def closing_hand(seconds: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Frame times and joints of a hand whose fingers close and open once, palm still."""
    t = np.arange(0.0, seconds, 1.0 / RATE)
    q = np.zeros((t.size, 25))
    q[:, 1] = 0.2
    curl = 0.5 - 0.5 * np.cos(2 * np.pi * t / seconds)  # 0 -> 1 -> 0
    q[:, FINGER_Q0:] = GEOMETRY.joint_rest + curl[:, None] * 0.8 * (GEOMETRY.joint_max - GEOMETRY.joint_rest)
    return t, q


def write_json(path, t, lm, **top) -> None:
    frames = [
        {"t": float(ti), "world_landmarks": None if p is None else p.tolist()}
        for ti, p in zip(t, lm, strict=True)
    ]
    path.write_text(json.dumps({**top, "frames": frames}))


def test_a_json_recording_becomes_the_joints_it_was_made_from(tmp_path):
    t, q = closing_hand()
    lm = landmarks_from_q(q, scaled_hand(GEOMETRY, 1.1, spread=1.05))
    path = tmp_path / "grasp.json"
    write_json(path, t, lm, handedness="right")
    track = read_landmarks(path)
    assert track.handedness == "right" and track.warnings == () and track.has_hand.all()
    got = joints_from_landmarks(track, GEOMETRY, dt=0.005)
    assert got.t[-1] == pytest.approx(t[-1], abs=0.005) and got.gaps == ()  # to the step
    truth = np.column_stack([np.interp(got.t, t, q[:, j]) for j in range(25)])
    error = np.degrees(np.abs(got.values[:, 3:] - truth[:, 3:]))
    assert error.max() < 2.0, error.max()


def test_json_lines_csv_and_json_hold_the_same_recording(tmp_path):
    t, q = closing_hand(1.0)
    lm = landmarks_from_q(q, GEOMETRY)
    write_json(tmp_path / "a.json", t, lm)
    (tmp_path / "a.jsonl").write_text(
        "".join(json.dumps({"t": float(ti), "world_landmarks": p.tolist(), "handedness": "Right"}) + "\n"
                for ti, p in zip(t, lm, strict=True))
    )  # fmt: skip
    rows = ["t," + ",".join(CSV_COLUMNS)]
    rows += [",".join(map(repr, [ti, *p.ravel().tolist()])) for ti, p in zip(t.tolist(), lm, strict=True)]
    (tmp_path / "a.csv").write_text("\n".join(rows) + "\n")
    tracks = [read_landmarks(tmp_path / f"a.{ext}") for ext in ("json", "jsonl", "csv")]
    for track in tracks:
        np.testing.assert_allclose(track.landmarks, lm, atol=1e-12)
        np.testing.assert_allclose(track.t, t - t[0], atol=1e-12)


def test_frames_without_a_hand_are_a_gap_held_when_long(tmp_path):
    t, q = closing_hand()
    lm = list(landmarks_from_q(q, GEOMETRY))
    for i in range(40, 52):  # 0.4 s without a hand (the tracker lost it)
        lm[i] = None
    path = tmp_path / "lost.json"
    write_json(path, t, lm)
    track = read_landmarks(path)
    assert track.has_hand.sum() == len(t) - 12
    got = joints_from_landmarks(track, GEOMETRY, dt=0.01)
    assert got.gaps and all(a == pytest.approx(t[39]) and b == pytest.approx(t[52]) for _, a, b in got.gaps)


def test_a_frame_with_nan_points_is_dropped_with_a_warning_naming_it(tmp_path):
    t, q = closing_hand(1.0)
    lm = landmarks_from_q(q, GEOMETRY)
    lm[7, 3, 1] = np.nan
    path = tmp_path / "nan.json"
    write_json(path, t, list(lm))  # json.dumps writes the NaN as NaN, which json.loads reads back
    assert "NaN" in path.read_text()
    track = read_landmarks(path)
    assert not track.has_hand[7] and track.has_hand.sum() == len(t) - 1
    assert track.warnings == (f"1 frame(s) with NaN points dropped: {path}: frames[7]",)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda lm: lm * 100.0, r"frames\[0\]: world_landmarks: the hand looks like it is in centimetres"),
        (lambda lm: lm * 1000.0, "in millimetres"),
        (lambda lm: lm * 0.2, "too small to be a hand"),
        (lambda lm: lm * 4.0, "too large to be a hand"),
        (lambda lm: lm[:, :20], r"frames\[0\]: world_landmarks: a hand has 21 landmarks of 3 coordinates"),
    ],
)
def test_a_recording_that_is_not_a_hand_in_metres_is_refused_naming_the_frame(tmp_path, edit, message):
    t, q = closing_hand(0.5)
    path = tmp_path / "bad.json"
    write_json(path, t, list(edit(landmarks_from_q(q, GEOMETRY))))
    with pytest.raises(ConfigError, match=message):
        read_landmarks(path)


def test_time_going_backwards_and_two_hands_are_refused(tmp_path):
    _, q = closing_hand(0.5)
    lm = landmarks_from_q(q, GEOMETRY)
    back = [{"t": 0.1, "world_landmarks": lm[0].tolist()}, {"t": 0.05, "world_landmarks": lm[1].tolist()}]
    (tmp_path / "back.jsonl").write_text("\n".join(json.dumps(f) for f in back))
    with pytest.raises(ConfigError, match=r"back.jsonl:2: t: time goes backwards \(0.1 -> 0.05\)"):
        read_landmarks(tmp_path / "back.jsonl")
    two = [{"t": 0.0, "world_landmarks": lm[0].tolist(), "handedness": "Right"},
           {"t": 0.1, "world_landmarks": lm[1].tolist(), "handedness": "Left"}]  # fmt: skip
    (tmp_path / "two.jsonl").write_text("\n".join(json.dumps(f) for f in two))
    with pytest.raises(ConfigError, match="both a left and a right hand"):
        read_landmarks(tmp_path / "two.jsonl")


def test_an_unknown_suffix_names_the_types_read(tmp_path):
    (tmp_path / "hand.bvh").write_text("HIERARCHY\n")
    with pytest.raises(ConfigError, match=r"unknown landmark file type '.bvh'; use .json, .jsonl or .csv"):
        read_landmarks(tmp_path / "hand.bvh")


def test_the_shipped_recordings_hold_the_simulated_grasp_they_were_made_from():
    """config/motion/ (tools/make_recordings.py): the landmark recording of another hand, with noise
    and a lost hand, and the joint CSV of the same grasp, agree."""
    from sim.infra.paths import config_dir
    from sim.motion.jointcsv import read_joint_csv

    joints = read_joint_csv(config_dir() / "motion" / "grasp_joints.csv")
    track = read_landmarks(config_dir() / "motion" / "grasp_landmarks.json")
    assert (~track.has_hand).sum() == 6 and track.t[-1] == pytest.approx(joints.t[-1])
    got = joints_from_landmarks(track, GEOMETRY, dt=1 / 30)
    (lost_from, lost_to), *_ = {(a, b) for _, a, b in got.gaps}  # the 0.2 s without a hand, held
    assert lost_to - lost_from == pytest.approx(7 / 30, abs=1e-3)  # times written to 0.1 ms
    seen = (got.t <= lost_from) | (got.t >= lost_to)
    truth = np.column_stack([np.interp(got.t, joints.t, joints.q[:, j]) for j in range(25)])
    rms = np.sqrt(np.mean(np.degrees(got.values[seen, 3:] - truth[seen, 3:]) ** 2, axis=0))
    # 30 Hz frames average half the noise that 60 Hz do: the 20 mm pinky distal is the worst (6.3 deg)
    assert rms.max() < 8.0 and np.median(rms) < 3.0, rms
    curled = truth[:, FINGER_Q0 + 3] > 0.5  # index_proximal_x: the fingers closed on the ball
    assert curled.any() and (got.values[curled, FINGER_Q0 + 3] > 0.3).all()
