"""The CSV log: flushed rows, sidecar, exact round trip, truncated last line tolerated."""

import json
import math

import pytest

from sim.infra.csvlog import CsvLogWriter, read_csv_log, sidecar_path
from sim.infra.errors import ConfigError


def test_round_trip_is_exact(tmp_path):
    path = tmp_path / "run.csv"
    values = [0.1 + 0.2, 1e-17, -3.0, 12345.678901234567]
    with CsvLogWriter(path, ["t", "phase", "a"], {"units": "SI"}) as log:
        for v in values:
            log.write([v, "approach", True])
    back = read_csv_log(path, required=["t", "a"])
    assert back.floats("t") == values
    assert back.column("phase") == ["approach"] * 4
    assert back.floats("a") == [1.0] * 4
    assert back.meta["units"] == "SI" and back.meta["rows"] == 4
    assert back.warnings == []
    assert sidecar_path(path) == tmp_path / "run.meta.json"


def test_each_row_is_on_disk_before_close(tmp_path):
    path = tmp_path / "run.csv"
    log = CsvLogWriter(path, ["t", "x"], {})
    log.write([0.0, 1.5])
    assert path.read_text().splitlines() == ["t,x", "0.0,1.5"]
    assert json.loads(sidecar_path(path).read_text())["columns"] == ["t", "x"]
    log.close()
    log.close()  # idempotent


def test_truncated_last_line_is_a_warning(tmp_path):
    path = tmp_path / "cut.csv"
    path.write_text("t,x,y\n0.0,1,2\n0.01,1")
    back = read_csv_log(path)
    assert len(back.rows) == 1
    assert back.warnings and "cut.csv:3: last row is incomplete" in back.warnings[0]


def test_malformed_middle_row_and_missing_column_are_errors(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,x\n0.0,1\n0.01\n0.02,3\n")
    with pytest.raises(ConfigError, match=r"bad\.csv:3: row has 1 cells"):
        read_csv_log(path)
    with pytest.raises(ConfigError, match=r"bad\.csv:1: missing columns: q"):
        read_csv_log(path, required=["q"])


def test_nan_cells_read_as_nan(tmp_path):
    path = tmp_path / "n.csv"
    with CsvLogWriter(path, ["t"], {}) as log:
        log.write([math.nan])
    assert math.isnan(read_csv_log(path).floats("t")[0])
