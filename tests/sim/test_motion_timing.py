"""Captured frames onto the simulation step (sim.motion.resample), and the joint CSV reader that
motion and replay share (sim.motion.jointcsv)."""

from __future__ import annotations

import numpy as np
import pytest

from sim.infra.errors import ConfigError
from sim.motion.jointcsv import read_joint_csv
from sim.motion.resample import resample
from sim.names import JOINT_INDEX


@pytest.mark.parametrize("rate", [10.0, 30.0, 60.0, 240.0])
def test_any_frame_rate_from_10_to_240_hz_lands_on_the_step(rate):
    t = np.arange(0.0, 2.0 + 1e-9, 1.0 / rate)
    x = np.column_stack([0.3 * t, np.sin(t)])  # a ramp is exact under linear interpolation
    got = resample(t, x, 0.005)
    assert got.t[0] == 0.0 and got.t[-1] == pytest.approx(2.0) and len(got.t) == 401
    np.testing.assert_allclose(got.values[:, 0], 0.3 * got.t, atol=1e-12)
    np.testing.assert_allclose(got.values[:, 1], np.sin(got.t), atol=0.5 / rate**2 + 1e-9)
    assert got.gaps == ()


def test_a_short_gap_is_interpolated_and_a_long_one_is_held_and_reported():
    t = np.array([0.0, 0.1, 0.15, 0.2, 0.6, 0.65])  # 0.05 s apart, but 0.2 -> 0.6 is lost
    x = np.array([[0.0], [1.0], [1.5], [2.0], [6.0], [6.5]])
    x[1, 0] = np.nan  # one frame without this value: 0.0 -> 0.15 is 0.15 s, beyond 0.1
    got = resample(t, x, 0.05, max_gap_s=0.1)
    by_t = dict(zip(np.round(got.t, 3), got.values[:, 0], strict=True))
    assert by_t[0.05] == 0.0 and by_t[0.1] == 0.0  # held across the lost 0.15 s
    assert by_t[0.4] == 2.0 and by_t[0.55] == 2.0  # held across the lost 0.4 s
    assert by_t[0.6] == pytest.approx(6.0) and by_t[0.65] == pytest.approx(6.5)
    assert got.gaps == ((0, 0.0, 0.15), (0, 0.2, 0.6))
    within = resample(t, x, 0.05, max_gap_s=0.5)  # both within the bound: interpolated
    assert within.gaps == ()
    assert dict(zip(np.round(within.t, 3), within.values[:, 0], strict=True))[0.4] == pytest.approx(4.0)


def test_a_palm_turning_through_pi_is_not_turned_back_the_long_way():
    t = np.array([0.0, 0.1])
    x = np.array([[3.1], [-3.1]])  # 0.08 rad across ±π
    assert abs(resample(t, x, 0.05, unwrap=(0,)).values[1, 0] - 3.14) < 0.01
    assert abs(resample(t, x, 0.05).values[1, 0]) < 0.01  # not an angle: straight through 0


@pytest.mark.parametrize(
    ("t", "values", "dt", "message"),
    [
        ([0.0, 0.2, 0.1], [[0], [1], [2]], 0.01, "must not decrease"),
        ([0.0, np.nan], [[0], [1]], 0.01, "must be finite"),
        ([0.0, 0.1], [[0], [1]], 0.0, "dt must be > 0"),
        ([0.0, 0.1], [0, 1], 0.01, r"must be \(F,\) and \(F, C\)"),
    ],
)
def test_bad_frames_are_refused(t, values, dt, message):
    with pytest.raises(ValueError, match=message):
        resample(np.array(t), np.array(values, dtype=float), dt)


def test_a_joint_csv_may_hold_any_subset_of_the_joints(tmp_path):
    path = tmp_path / "captured.csv"
    path.write_text("t,index_proximal_x,palm_ty\n1.0,0.1,0.2\n1.5,0.4,0.25\n")
    track = read_joint_csv(path)
    np.testing.assert_allclose(track.t, [0.0, 0.5])  # from the first frame
    assert sorted(track.joints_present) == ["index_proximal_x", "palm_ty"]
    np.testing.assert_allclose(track.q[:, JOINT_INDEX["index_proximal_x"]], [0.1, 0.4])
    assert np.isnan(track.q[:, JOINT_INDEX["middle_distal_x"]]).all()  # absent: NaN, for the caller to fill


def test_a_joint_csv_with_an_unknown_joint_names_it_and_the_line(tmp_path):
    path = tmp_path / "captured.csv"
    path.write_text("t,index_proximal_x,index_knuckle_z\n0,0.1,0\n")
    with pytest.raises(ConfigError, match=r"captured.csv:1: joints the hand does not know: index_knuckle_z"):
        read_joint_csv(path)
