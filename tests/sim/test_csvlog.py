"""The CSV log: flushed rows, sidecar, exact round trip, truncated last line tolerated."""

import json
import math

import pytest

from sim.infra.csvlog import CsvLogWriter, read_csv_log, sidecar_path
from sim.infra.errors import ConfigError, OutputError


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


# ------------------------------------------------------------------ what a log reader refuses or accepts


def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbft,x\n0.0,1\n")
    back = read_csv_log(path, required=["t"])
    assert back.columns == ["t", "x"] and back.floats("t") == [0.0]


def test_a_duplicated_column_is_refused(tmp_path):
    path = tmp_path / "dup.csv"
    path.write_text("t,q.a,q.a\n0.0,1,2\n")
    with pytest.raises(ConfigError, match=r"dup\.csv:1: column 'q\.a' appears more than once"):
        read_csv_log(path)


@pytest.mark.parametrize(
    ("data", "message"),
    [(b"t,x\n0.0,\xff\n", r"b\.csv:2: not UTF-8 text"), (b"t,x\n0.0,1\x00\n", r"b\.csv:2: contains a NUL")],
)
def test_binary_logs_are_one_line_errors(tmp_path, data, message):
    path = tmp_path / "b.csv"
    path.write_bytes(data)
    with pytest.raises(ConfigError, match=message):
        read_csv_log(path)


def test_a_sidecar_that_is_not_an_object_is_a_warning(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("t\n0\n")
    sidecar_path(path).write_text("[1, 2]")
    back = read_csv_log(path)
    assert back.meta == {} and "not a JSON object" in back.warnings[0]


# ------------------------------------------------------------------ what a log writer refuses to destroy


def test_an_existing_log_is_not_overwritten_without_force(tmp_path):
    path = tmp_path / "old.csv"
    path.write_text("precious\n")
    with pytest.raises(OutputError, match=r"old\.csv: the log already exists: pass --force"):
        CsvLogWriter(path, ["t"], {})
    assert path.read_text() == "precious\n" and not sidecar_path(path).exists()
    with CsvLogWriter(path, ["t"], {}, force=True) as log:
        log.write([1.0])
    assert path.read_text() == "t\n1.0\n"


def test_an_existing_sidecar_is_not_overwritten_either(tmp_path):
    path = tmp_path / "run.csv"
    sidecar_path(path).write_text("{}")
    with pytest.raises(OutputError, match=r"run\.meta\.json: the log sidecar already exists"):
        CsvLogWriter(path, ["t"], {})
    assert not path.exists()


def test_an_input_is_never_overwritten_even_with_force(tmp_path):
    src = tmp_path / "src.csv"
    src.write_text("t\n0\n")
    with pytest.raises(OutputError, match=r"would overwrite .*src\.csv, an input of this run"):
        CsvLogWriter(src, ["t"], {}, force=True, inputs=[src])
    assert src.read_text() == "t\n0\n"


def test_a_lazy_log_writes_nothing_until_its_first_row(tmp_path):
    path = tmp_path / "lazy.csv"
    log = CsvLogWriter(path, ["t"], {}, lazy=True)
    assert not path.exists() and not log.created
    log.close()
    assert not path.exists() and not sidecar_path(path).exists()
    with CsvLogWriter(path, ["t"], {}, lazy=True) as log:
        log.write([0.5])
    assert read_csv_log(path).floats("t") == [0.5]


def test_unique_names_never_share_a_file(tmp_path):
    path = tmp_path / "runs" / "dry-run-20250101-120000.csv"
    a = CsvLogWriter(path, ["t"], {"who": "a"}, lazy=True, unique=True)
    b = CsvLogWriter(path, ["t"], {"who": "b"}, lazy=True, unique=True)
    a.write([1.0])
    b.write([2.0])
    a.close()
    b.close()
    assert a.path == path and b.path == path.with_name("dry-run-20250101-120000-2.csv")
    assert read_csv_log(a.path).meta["who"] == "a" and read_csv_log(b.path).meta["who"] == "b"
    assert read_csv_log(b.path).floats("t") == [2.0]


SMALL_FILES = """
import resource, sys
from sim.infra.csvlog import CsvLogWriter
from sim.infra.errors import OutputError
resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))
log = CsvLogWriter(sys.argv[1], ["t", "x"], {})
try:
    for i in range(10000):
        log.write([float(i), "y" * 20])
except OutputError as err:
    print(err, log.rows)
log.close()
print("closed")
"""


def test_a_write_past_the_file_size_limit_is_one_error_and_keeps_the_rows(tmp_path):
    import subprocess
    import sys

    path = tmp_path / "full.csv"
    proc = subprocess.run(
        [sys.executable, "-c", SMALL_FILES, str(path)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    first, closed = proc.stdout.splitlines()
    message, rows = first.rsplit(" ", 1)
    kept = f"(the {rows} rows written before it are kept)"
    assert message == f"{path}: cannot write the log: File too large {kept}"
    assert closed == "closed"
    back = read_csv_log(path)  # every complete row reads back; at most a cut last line is dropped
    assert len(back.rows) in (int(rows), int(rows) - 1) and int(rows) > 10
    assert len(back.warnings) <= 1
