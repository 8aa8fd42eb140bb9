"""Drive logs: written per cycle, read back as replay targets, bad logs refused with file:line."""

import math

import numpy as np
import pytest

from bridge.drivelog import CycleRecord, DriveLogWriter, columns, read_targets
from bridge.errors import LogFormatError
from sim.infra.csvlog import read_csv_log
from sim.names import JOINTS

IDS = [1, 2, 7]


def _record(t, fail=None):
    q = [0.01 * i + t for i in range(len(JOINTS))]
    goals = {sid: 2048 + sid for sid in IDS}
    pos = {sid: (None if sid == fail else 2040 + sid) for sid in IDS}
    loads = {sid: (None if sid == fail else -5) for sid in IDS}
    return CycleRecord(t, "close", q, goals, pos, loads, cycle_ms=0.4, event="")


def test_round_trip_and_failed_reads_are_never_fresh(tmp_path):
    path = tmp_path / "drive.csv"
    with DriveLogWriter(path, IDS, {"hand": {"sha256": "x"}}) as log:
        for k in range(5):
            log.write(_record(0.01 * k, fail=2 if k == 3 else None))
    raw = read_csv_log(path)
    assert raw.columns == columns(IDS)
    assert raw.meta["format"] == "graspbridge-drive-log" and raw.meta["rows"] == 5
    assert raw.column("ok.2") == ["1", "1", "1", "0", "1"]
    assert raw.column("pos.2")[3] == "" and raw.column("load.2")[3] == ""
    targets = read_targets(path, needed_joints=JOINTS[6:])
    assert targets.q.shape == (5, 25)
    np.testing.assert_array_equal(targets.q[2], _record(0.02).q)
    np.testing.assert_allclose(targets.t, [0.0, 0.01, 0.02, 0.03, 0.04])


def _write_log(path, header, rows):
    path.write_text(",".join(header) + "\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))


def test_time_going_backwards_is_refused(tmp_path):
    path = tmp_path / "back.csv"
    _write_log(path, ["t", "q.index_proximal_x"], [[0.0, 0.1], [0.02, 0.2], [0.01, 0.3]])
    with pytest.raises(LogFormatError, match=r"back\.csv:4: t: time goes backwards"):
        read_targets(path, needed_joints=["index_proximal_x"])


def test_nan_target_is_refused(tmp_path):
    path = tmp_path / "nan.csv"
    _write_log(path, ["t", "q.index_proximal_x"], [[0.0, 0.1], [0.01, "nan"]])
    with pytest.raises(LogFormatError, match=r"nan\.csv:3: q\.index_proximal_x: not a finite number"):
        read_targets(path, needed_joints=["index_proximal_x"])


def test_unknown_joint_and_missing_column_are_refused(tmp_path):
    path = tmp_path / "unk.csv"
    _write_log(path, ["t", "q.index_proximal_x", "q.sixth_finger_x"], [[0.0, 0.1, 0.0]])
    with pytest.raises(LogFormatError, match="joints the hand does not know: sixth_finger_x"):
        read_targets(path)
    path2 = tmp_path / "miss.csv"
    _write_log(path2, ["t", "q.index_proximal_x"], [[0.0, 0.1]])
    with pytest.raises(LogFormatError, match="missing columns for joints: middle_proximal_x"):
        read_targets(path2, needed_joints=["index_proximal_x", "middle_proximal_x"])


def test_a_simulation_trajectory_is_a_valid_target_source(tmp_path):
    path = tmp_path / "sim.csv"
    header = ["t", "phase", *JOINTS, "palm.x", "palm.contact"]
    rows = [[0.5 + 0.01 * k, "close", *([0.1] * 25), 0.0, 0] for k in range(3)]
    _write_log(path, header, rows)
    targets = read_targets(path, needed_joints=JOINTS)
    assert targets.t[0] == 0.0 and math.isclose(targets.t[-1], 0.02)
    assert targets.phases == ["close"] * 3
