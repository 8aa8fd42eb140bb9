"""`graspbridge sweep` at scale: workers, chunks, the same bytes everywhere, grid hygiene, output
paths checked first, a stopped sweep keeps complete rows, and Dask (with a worker killed mid-sweep)."""

import csv
import io
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import sim.sweep
from bridge.cli import main

ROOT = Path(__file__).resolve().parents[2]
# 4 x 4 x 3 = 48 points; radius 0.05 starts below the ground (12), mass -1 is never valid (12, 3 of
# them with radius 0.05): 21 invalid, 27 run
SMALL = [
    "--grid",
    "object.radius=0.02,0.03,0.04,0.05",
    "--grid",
    "object.mass=0.3,1,-1,2",
    "--grid",
    "hand.lift_force=8,12,20",
    "--set",
    "duration=0.6",
]


def values(n, lo, hi):
    return ",".join(f"{lo + (hi - lo) * i / (n - 1):.6g}" for i in range(n))


def rows_of(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def sweep(tmp_path, name, *extra, capsys=None):
    out = tmp_path / name
    code = main(["sweep", *SMALL, "--out", str(out), "--json", *extra])
    summary = json.loads(capsys.readouterr().out) if capsys is not None else None
    return code, out, summary


def test_every_core_one_core_and_any_chunk_size_write_the_same_bytes(tmp_path, capsys):
    code, one, s1 = sweep(tmp_path, "one.csv", "--workers", "1", "--chunk", "48", capsys=capsys)
    assert code == 0 and s1["workers"] == 1
    code, two, s2 = sweep(tmp_path, "two.csv", "--workers", "2", "--chunk", "5", capsys=capsys)
    assert code == 0 and s2["workers"] == 2 and s2["chunk"] == 5
    assert one.read_bytes() == two.read_bytes()
    rows = rows_of(one)
    assert [r["scenario"] for r in rows] == [f"default#{i}" for i in range(48)]
    for s in (s1, s2):
        assert s["scenarios"] == 48 and s["invalid"] == 21 and s["run"] == 27
        assert s["passed"] + s["failed"] == s["run"]
        assert s["pass_rate"] == s["passed"] / s["run"]  # invalid points are not failures
        assert s["scenarios_per_s"] > 0
    assert s1["passed"] == sum(r["passed"] == "1" for r in rows)


def test_the_default_is_every_usable_core(tmp_path, capsys):
    code, _, summary = sweep(tmp_path, "s.csv", "--chunk", "4", capsys=capsys)
    assert code == 0 and summary["workers"] == min(len(os.sched_getaffinity(0)), 12)


def test_the_text_summary_counts_invalid_points_apart_and_reports_the_rate(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["sweep", *SMALL, "--out", str(out), "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "scenario #6 not run: --grid object.mass=-1: must be > 0, got -1.0" in text
    assert "... and 11 more not run" in text
    assert re.search(r"\d+/27 scenarios pass \(\d+%\); 21 invalid, not run; wrote ", text)
    assert re.search(r"27 scenarios in [\d.]+ s: [\d,]+ scenarios/s on 1 worker", text)


def test_progress_goes_to_stderr_on_a_terminal(tmp_path, capsys, monkeypatch):
    class FakeTty(io.StringIO):
        def isatty(self):
            return True

    err = FakeTty()
    monkeypatch.setattr(sys, "stderr", err)
    argv = [
        "sweep",
        "--grid",
        "object.mass=0.5,1,2",
        "--set",
        "duration=0.2",
        "--chunk",
        "1",
        "--workers",
        "1",
    ]
    assert main([*argv, "--out", str(tmp_path / "s.csv"), "--json"]) == 0
    assert "\rsweep of 3 scenarios: scenario 3/3" in err.getvalue()
    assert json.loads(capsys.readouterr().out)["scenarios"] == 3  # stdout stays pure JSON


def test_a_grid_over_the_cap_is_refused_before_running(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(sim.sweep, "run_chunk", _must_not_run)
    out = tmp_path / "big.csv"
    # 7.68 M points: issue 13's grid; refused at once, nothing written
    big = ["--grid", f"object.mass={values(40, 0.1, 2)}", "--grid", f"hand.lift_force={values(40, 5, 25)}"]
    big += ["--grid", f"hand.finger_rate={values(40, 1, 3)}", "--grid", f"hand.aim_rate={values(120, 1, 3)}"]
    t0 = time.perf_counter()
    assert main(["sweep", *big, "--out", str(out)]) == 2
    assert time.perf_counter() - t0 < 5
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "7,680,000 points" in err and "--max-scenarios" in err
    assert not out.exists()
    assert main(["sweep", "--grid", "object.mass=1,2,3", "--max-scenarios", "2", "--out", str(out)]) == 2
    assert "3 points, over the limit of 2" in capsys.readouterr().err


def _must_not_run(spec, chunk):
    raise AssertionError("a chunk ran")


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--grid", "object.mass=1", "--grid", "object.mass=2"], "--grid: object.mass is given twice"),
        (["--grid", "object.mass=1,[2"], "--grid object.mass=[2: cannot parse value '[2'"),
        (["--grid", "object.mass=,"], "--grid object.mass=,: no values"),
        (["--grid", "object.mas=1,2"], "--grid object.mas=1: unknown key"),
        (["--grid", "object.mass=1", "--workers", "0"], "--workers: must be >= 1, got 0"),
        (["--grid", "object.mass=1", "--chunk", "0"], "--chunk: must be >= 1, got 0"),
        (["--grid", "object.mass=1", "--workers", "2", "--dask", "tcp://127.0.0.1:1"], "--workers does not"),
        (["--grid", "object.mass=1", "--dask-timeout", "nan"], "--dask-timeout: must be"),
    ],
)
def test_bad_input_is_one_line_exit_2_before_anything_runs(tmp_path, capsys, monkeypatch, argv, expected):
    monkeypatch.setattr(sim.sweep, "run_chunk", _must_not_run)
    out = tmp_path / "s.csv"
    assert main(["sweep", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("graspbridge: error: ") and expected in err, err
    assert not out.exists()


def test_scientific_notation_in_a_grid_value_is_a_number(tmp_path, capsys):
    out = tmp_path / "s.csv"
    argv = ["sweep", "--grid", "epsilon.finger=5e-4,1e-3", "--set", "duration=0.2", "--out", str(out)]
    assert main(argv) == 0
    assert [r["epsilon.finger"] for r in rows_of(out)] == ["0.0005", "0.001"]
    assert all(not r["error"] for r in rows_of(out))


def test_a_grid_where_every_point_is_invalid_is_exit_2_with_the_reason(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["sweep", "--grid", "object.mass=-1,-2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "every grid point is invalid" in err and "--grid object.mass=-1: must be > 0" in err
    assert [r["error"] for r in rows_of(out)][1] == "--grid object.mass=-2: must be > 0, got -2.0"


@pytest.mark.parametrize(
    ("target", "expected"),
    [
        ("{tmp}", "is a directory"),
        ("{tmp}/nodir/x.csv", "folder {tmp}/nodir does not exist"),
        ("{tmp}/old.csv", "already exists: pass --force to overwrite it"),
        ("/dev/full", "cannot write the sweep CSV under /dev"),
        ("/proc/x.csv", "cannot write the sweep CSV under /proc"),
    ],
)
def test_an_unusable_output_path_is_refused_before_any_point_runs(
    tmp_path, capsys, monkeypatch, target, expected
):
    monkeypatch.setattr(sim.sweep, "run_chunk", _must_not_run)
    old = tmp_path / "old.csv"
    old.write_text("an earlier result\n")
    path = target.format(tmp=tmp_path)
    assert main(["sweep", "--grid", "object.mass=1,2", "--out", path]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected.format(tmp=tmp_path) in err, err
    assert old.read_text() == "an earlier result\n"


def test_force_overwrites_an_existing_csv(tmp_path, capsys):
    out = tmp_path / "old.csv"
    out.write_text("an earlier result\n")
    argv = ["sweep", "--grid", "object.mass=1,2", "--set", "duration=0.2", "--out", str(out), "--force"]
    assert main(argv) == 0
    assert len(rows_of(out)) == 2


def test_dask_without_the_extra_is_one_line_naming_the_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` raises ImportError
    out = tmp_path / "s.csv"
    assert main(["sweep", "--grid", "object.mass=1,2", "--out", str(out), "--dask", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'graspbridge[dask]'" in err
    assert not out.exists()


# --- a stopped sweep ------------------------------------------------------------------------------


def _million_point_sweep(out, *extra):
    grid = ["--grid", f"object.mass={values(100, 0.1, 2)}", "--grid", f"hand.lift_force={values(100, 5, 25)}"]
    grid += ["--grid", f"hand.finger_rate={values(100, 1, 3)}"]
    cmd = [sys.executable, "-m", "bridge", "sweep", *grid, "--set", "duration=0.05", "--out", str(out)]
    return subprocess.Popen(
        [*cmd, "--chunk", "128", *extra],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )


def _end(proc):
    """A sweep that did not end by itself is killed with its workers (its own process group or not)."""
    if proc.poll() is None:
        for pid in [*_children(proc.pid), proc.pid]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        proc.wait()


def _peak_rss_mib(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return 0.0


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "workers"), [(signal.SIGINT, "2"), (signal.SIGTERM, "1")])
def test_a_stopped_million_point_sweep_leaves_complete_rows_in_order(tmp_path, sig, workers):
    out = tmp_path / "big.csv"
    proc = _million_point_sweep(out, "--workers", workers)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.read_text().count("\n") > 300:  # streaming: rows within seconds
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    peak = _peak_rss_mib(proc.pid)
    # Ctrl-C reaches the whole foreground group (workers included); SIGTERM only the sweep
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        _end(proc)
    assert proc.returncode == 128 + sig, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    m = re.search(rf"stopped by signal {int(sig)}: wrote ([\d,]+) of 1,000,000 rows", err)
    assert m, err
    written = int(m.group(1).replace(",", ""))
    text = out.read_text()
    assert text.endswith("\n")
    rows = rows_of(out)
    assert len(rows) == written and written % 128 == 0 and written >= 256
    assert [r["scenario"] for r in rows] == [f"default#{i}" for i in range(written)]
    width = len(next(csv.reader(text.splitlines()[:1])))
    assert all(len(line) == width for line in csv.reader(text.splitlines()))
    assert peak < 1024, f"peak RSS {peak:.0f} MiB for a million-point grid"  # bounded by the chunk


def _children(pid):
    out = []
    for stat_file in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat_file.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat_file.parent.name))
    return out


@pytest.mark.slow
def test_a_local_worker_that_dies_is_replaced_and_no_row_is_lost(tmp_path, capsys):
    grid = ["--grid", f"object.mass={values(80, 0.1, 2)}", "--grid", f"hand.lift_force={values(25, 5, 25)}"]
    argv = ["sweep", *grid, "--set", "duration=2", "--chunk", "25"]
    local = tmp_path / "one.csv"
    assert main([*argv, "--workers", "1", "--out", str(local)]) == 0
    capsys.readouterr()
    out = tmp_path / "two.csv"
    cmd = [sys.executable, "-m", "bridge", *argv, "--workers", "2", "--out", str(out)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if out.exists() and out.read_text().count("\n") > 1:  # the workers are busy
            break
        time.sleep(0.01)
    workers = _children(proc.pid)
    assert workers and proc.poll() is None, proc.communicate()
    os.kill(workers[0], signal.SIGKILL)
    try:
        stdout, err = proc.communicate(timeout=60)
    finally:
        _end(proc)
    assert proc.returncode == 0, err
    assert "a worker process died" in err and "with new workers (restart 1 of 3)" in err, err
    assert "Traceback" not in err and "2,000 scenarios in" in stdout
    assert out.read_bytes() == local.read_bytes()  # complete, ordered, nothing twice


# --- Dask -----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None, host="127.0.0.1"
    ) as c:
        yield c


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_a_dask_sweep_writes_the_same_bytes_as_a_local_one(tmp_path, capsys, cluster):
    code, local, _ = sweep(tmp_path, "local.csv", "--workers", "1", "--chunk", "7", capsys=capsys)
    assert code == 0
    code, remote, summary = sweep(tmp_path, "dask.csv", "--dask", cluster.scheduler_address, capsys=capsys)
    assert code == 0 and summary["engine"] == "dask" and summary["workers"] == 2
    assert remote.read_bytes() == local.read_bytes()


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_dask_worker_killed_while_it_holds_a_chunk_loses_no_rows(tmp_path, capsys, cluster):
    from distributed import Client

    grid = ["--grid", f"object.mass={values(8, 0.2, 2)}", "--grid", f"hand.lift_force={values(16, 8, 24)}"]
    argv = ["sweep", *grid, "--set", "duration=3", "--chunk", "16", "--json"]
    local = tmp_path / "local.csv"
    assert main([*argv, "--workers", "1", "--out", str(local)]) == 0
    capsys.readouterr()

    killed = {}
    observer = Client(cluster.scheduler_address, set_as_default=False)

    def executing(dask_worker):
        return [ts.key for ts in dask_worker.state.executing if "graspbridge-sweep" in str(ts.key)]

    def kill_one_busy_worker():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            try:
                busy = {a: keys for a, keys in observer.run(executing).items() if keys}
            except Exception:
                busy = {}
            if busy:
                address, keys = next(iter(busy.items()))
                pid = observer.run(os.getpid, workers=[address])[address]
                os.kill(pid, signal.SIGKILL)
                killed.update(address=address, key=keys[0], pid=pid)
                return
            time.sleep(0.01)

    killer = threading.Thread(target=kill_one_busy_worker, daemon=True)
    killer.start()
    try:
        remote = tmp_path / "dask.csv"
        assert main([*argv, "--dask", cluster.scheduler_address, "--out", str(remote)]) == 0
        killer.join(timeout=5)
        assert killed, "no worker was seen holding a chunk"
        summary = json.loads(capsys.readouterr().out)
        assert summary["scenarios"] == 128 and summary["run"] == 128
        assert remote.read_bytes() == local.read_bytes()  # complete and ordered
        # The scheduler's log: the chunk the dead worker held went back to be run again elsewhere.
        story = observer.run_on_scheduler(lambda dask_scheduler, k=killed["key"]: dask_scheduler.story(k))
        processing = [t for t in story if t[0] == killed["key"] and t[2] == "processing"]
        assert len(processing) >= 2, story
        with pytest.raises(ProcessLookupError):
            os.kill(killed["pid"], 0)
    finally:
        observer.close()


def test_a_sweep_leaves_sigpipe_ignored_so_a_dead_workers_pipe_is_an_error_not_a_stop():
    """A write to the pipe of a pool worker that died raises SIGPIPE; handled as a stop it ended the
    sweep with exit 141 instead of letting the pool be replaced (seen in a loaded full test run)."""
    from bridge.commands.sweep import SWEEP_STOP_SIGNALS, _StopSignals
    from bridge.guard import STOP_SIGNALS

    assert signal.SIGPIPE in STOP_SIGNALS and signal.SIGPIPE not in SWEEP_STOP_SIGNALS
    assert set(STOP_SIGNALS) - set(SWEEP_STOP_SIGNALS) == {signal.SIGPIPE}
    before = signal.getsignal(signal.SIGPIPE)
    with _StopSignals():
        assert signal.getsignal(signal.SIGPIPE) == signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) not in (signal.SIG_DFL, signal.SIG_IGN)
    assert signal.getsignal(signal.SIGPIPE) == before
