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


def _csv_of(writer, rec):
    """What ``CsvLogWriter.write(writer.row(rec))`` puts in the file for ``rec``."""
    import csv
    import io

    from sim.infra.csvlog import cell_text

    text = io.StringIO()
    csv.writer(text, lineterminator="\n").writerow([cell_text(v) for v in writer.row(rec)])
    return text.getvalue()


def test_a_row_formatted_at_once_is_the_text_of_its_cells(tmp_path):
    # DriveLogWriter.line is what the CSV log writes: it must be the cells' text, exactly
    rng = np.random.default_rng(1)
    for ids, meas in [([1, 2, 3], ["index_proximal_x", "thumb_proximal_y"]), ([], []), ([5], [])]:
        w = DriveLogWriter(tmp_path / f"x{len(ids)}.csv", ids, {}, measured_joints=meas, lazy=True)
        for k in range(120):
            q = rng.normal(size=25)
            q[rng.integers(25)] = [np.nan, np.inf, -np.inf, 1e-300][k % 4]
            q_meas = None if k % 5 == 0 else np.where(rng.random(25) < 0.3, np.nan, rng.normal(size=25))
            goals = {s: int(rng.integers(0, 4096)) for s in ids if rng.random() < 0.9 or k % 2}
            pos = {s: None if rng.random() < 0.2 else int(rng.integers(-5, 4096)) for s in ids}
            loads = {s: None if rng.random() < 0.2 else int(rng.integers(-500, 500)) for s in ids}
            if k % 7 == 1 and ids:
                loads[ids[0]], goals[ids[-1]], pos[ids[0]] = True, np.int64(5), 3.0  # odd types
            temps = None if k % 3 else {s: None if rng.random() < 0.3 else 40 for s in ids}
            volts = None if k % 3 else {s: None if rng.random() < 0.3 else float(rng.normal(12)) for s in ids}
            event = ["", "a, b", 'say "x"', "line\nbreak", "cr\r", "plain; text"][k % 6]
            phase = ["close", "ramp", "odd,phase"][k % 3]
            rec = CycleRecord(
                float(rng.random()), phase, q, goals, pos, loads, float(rng.random()), 0.5, event, q_meas, k,
                temps, volts,
            )  # fmt: skip
            assert w.line(rec) == _csv_of(w, rec)
        stop = CycleRecord(1.0, "stop", np.full(25, np.nan), {}, {}, {}, event="stopped")
        assert w.line(stop) == _csv_of(w, stop)
