"""Long runs (issue 15): running statistics, bounded records, gzipped logs that survive a kill,
decimated logs that keep every event, the array-based mock obstacle, the progress line."""

from __future__ import annotations

import gzip
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from bridge.buses.mock import ManualClock, MockBus
from bridge.drivelog import CycleRecord, DriveLogWriter, read_targets
from bridge.formats.gzlog import GzipCsvLogWriter
from bridge.handfile import load_hand
from bridge.jointmap import JointMap
from bridge.runstats import RunningStats
from sim.infra.csvlog import read_csv_log
from sim.infra.errors import ConfigError
from sim.names import JOINTS

ROOT = Path(__file__).resolve().parents[2]
IDS = [1, 2, 7]


# ------------------------------------------------------------------ running statistics
def test_running_stats_are_exact_where_they_can_be_and_within_half_a_percent_elsewhere():
    rng = np.random.default_rng(3)
    samples = np.concatenate([rng.lognormal(0.0, 1.0, 5000), [0.0] * 10, [250.0]])
    stats = RunningStats()
    for x in samples:
        stats.add(float(x))
    assert stats.count == len(samples) and stats.min == 0.0 and stats.max == 250.0
    assert math.isclose(stats.mean, float(samples.mean()), rel_tol=1e-12)
    for p in (0.5, 0.9, 0.99):
        want = float(np.quantile(samples, p, method="lower"))
        hi = float(np.quantile(samples, p, method="higher"))
        got = stats.quantile(p)
        assert want * (1 - 0.005) <= got <= hi * (1 + 0.005), (p, got, want, hi)
    assert len(stats._bins) < 1000  # one entry per occupied bin, not per sample


def test_running_stats_of_one_value_and_of_none():
    stats = RunningStats()
    assert stats.median == 0.0 and stats.summary() == {"count": 0} and not stats
    for _ in range(1000):
        stats.add(3.7)
    assert stats.median == 3.7 and stats.quantile(0.99) == 3.7  # clamped to [min, max]: exact
    stats.add(float("nan"))
    stats.add(-1.0)
    assert stats.count == 1000  # not durations: left out
    with pytest.raises(ValueError, match="quantile"):
        stats.quantile(1.5)


# ------------------------------------------------------------------ bounded records
def _mock(**kw):
    return MockBus("mock", 1_000_000, {1: "xl330-m288", 2: "xl330-m288"}, clock=ManualClock(), **kw).open()


def test_the_mock_keeps_its_last_writes_only_unless_asked_for_all():
    bus = _mock(history=5)
    for k in range(40):
        bus.write_goals({1: 2000 + k, 2: 2000})
    assert len(bus.writes) <= 10 and bus.writes.kept()[-1].values == {1: 2039, 2: 2000}
    assert [w.values[1] for w in bus.writes.kept()] == list(range(2035, 2040))
    everything = _mock(history=None)
    for k in range(40):
        everything.write_goals({1: 2000 + k, 2: 2000})
    assert [w.values[1] for w in everything.writes] == list(range(2000, 2040))
    none = _mock(history=0)
    none.write_goals({1: 2100, 2: 2000})
    assert none.writes == [] and none.mock_servos[1].goal == 2100  # applied, not recorded
    with pytest.raises(Exception, match="history"):
        _mock(history=-1)


# ------------------------------------------------------------------ gzipped logs
def _record(t, event=""):
    q = [0.01 * i + t for i in range(len(JOINTS))]
    return CycleRecord(t, "close", q, {s: 2048 + s for s in IDS}, {s: 2040 + s for s in IDS},
                       {s: -5 for s in IDS}, cycle_ms=0.4, event=event)  # fmt: skip


def _gz_log(path, **kw):
    def make(columns, meta):
        return GzipCsvLogWriter(path, columns, meta, what="drive log")

    return DriveLogWriter(path, IDS, {"hand": {"sha256": "x"}}, make_writer=make, **kw)


def test_a_gzipped_log_holds_exactly_the_csv_log(tmp_path):
    plain, packed = tmp_path / "a.csv", tmp_path / "a.csv.gz"
    with DriveLogWriter(plain, IDS, {"hand": {"sha256": "x"}}) as a, _gz_log(packed) as b:
        for k in range(50):
            a.write(_record(0.01 * k, event="clamp" if k == 7 else ""))
            b.write(_record(0.01 * k, event="clamp" if k == 7 else ""))
    assert gzip.decompress(packed.read_bytes()) == plain.read_bytes()
    got, want = read_csv_log(packed), read_csv_log(plain)
    assert (got.columns, got.rows, got.warnings) == (want.columns, want.rows, [])
    assert got.meta["rows"] == 50 and got.meta["compression"] == "gzip"
    assert (tmp_path / "a.csv.gz.meta.json").is_file()
    t1, t2 = read_targets(packed, needed_joints=JOINTS[6:]), read_targets(plain, needed_joints=JOINTS[6:])
    np.testing.assert_array_equal(t1.q, t2.q)
    np.testing.assert_array_equal(t1.t, t2.t)


def test_a_gzipped_log_cut_anywhere_reads_back_up_to_its_last_complete_row(tmp_path):
    full = tmp_path / "full.csv.gz"
    with _gz_log(full) as log:
        for k in range(30):
            log.write(_record(0.01 * k))
    data = full.read_bytes()[:-8]  # no trailer: as a killed run leaves it (then cut further)
    rows_seen = []
    for cut in range(40, len(data), max(1, len(data) // 60)):
        part = tmp_path / f"cut{cut}.csv.gz"
        part.write_bytes(data[:cut])
        try:
            log = read_csv_log(part)
        except ConfigError as err:  # cut before the CSV header's first line ends
            assert "empty log" in str(err)
            continue
        assert any("ends early" in w for w in log.warnings)
        assert all(len(r) == len(log.columns) for r in log.rows)
        full_rows = read_csv_log(full).rows
        assert log.rows == full_rows[: len(log.rows)]  # a prefix: complete rows only
        rows_seen.append(len(log.rows))
    assert rows_seen == sorted(rows_seen) and rows_seen[-1] >= 29


def test_a_file_that_is_not_gzip_is_one_error(tmp_path):
    bad = tmp_path / "bad.csv.gz"
    bad.write_text("t,phase\n0,close\n")
    with pytest.raises(ConfigError, match="not a gzip file"):
        read_csv_log(bad)
    corrupt = tmp_path / "corrupt.csv.gz"
    corrupt.write_bytes(gzip.compress(b"t,phase\n" * 100)[:20] + b"\xff" * 50)
    with pytest.raises(ConfigError, match="corrupt gzip data"):
        read_csv_log(corrupt)


def _inflated_rows(path: Path) -> int:
    if not path.exists():
        return 0
    text = zlib.decompressobj(16 + zlib.MAX_WBITS).decompress(path.read_bytes())
    return max(0, text.count(b"\n") - 1)


def test_a_dry_run_killed_with_sigkill_leaves_a_gzipped_log_that_replays(tmp_path):
    """The real command, killed mid-run without a chance to close anything: its .csv.gz reads back
    to its last complete row, and replay takes it."""
    log = tmp_path / "killed.csv.gz"
    cmd = [sys.executable, "-m", "bridge", "dry-run", "--realtime", "--log", str(log), "--set", "duration=60"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while _inflated_rows(log) < 150:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run did not get under way"
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    got = read_csv_log(log)
    assert len(got.rows) >= 150 and any("ends early" in w for w in got.warnings)
    assert all(len(r) == len(got.columns) for r in got.rows)
    ts = [float(r[0]) for r in got.rows]
    assert ts == sorted(ts)
    hand = load_hand("mock25")
    targets = read_targets(log, needed_joints=hand.mapped_joints)
    assert len(targets.t) == len(got.rows)
    out = subprocess.run([sys.executable, "-m", "bridge", "replay", str(log), "--hand", "mock25", "--mock",
                          "--log", str(tmp_path / "replayed.csv.gz"), "--json"],
                         cwd=ROOT, capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["stopped_by"] == "end" and summary["log_bytes"] > 0 and summary["log_rows_per_s"] > 0


def test_a_gzipped_log_is_never_written_over_nor_made_by_a_run_that_never_started(tmp_path):
    log = tmp_path / "run.csv.gz"
    log.write_bytes(b"mine")
    cmd = [sys.executable, "-m", "bridge", "dry-run", "--log", str(log)]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 2 and "already exists" in out.stderr and log.read_bytes() == b"mine"
    never = tmp_path / "never.csv.gz"
    port = str(tmp_path / "no-such-port")
    cmd = [
        sys.executable,
        "-m",
        "bridge",
        "drive",
        "--hand",
        "sim25",
        "--port",
        port,
        "--yes",
        "--log",
        str(never),
    ]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 2 and not never.exists() and not (tmp_path / "never.csv.gz.meta.json").exists()


# ------------------------------------------------------------------ --log-every
def test_log_every_decimates_the_rows_but_keeps_every_event_and_phase_start(tmp_path):
    full, every = tmp_path / "full.csv", tmp_path / "every.csv"
    base = [sys.executable, "-m", "bridge", "dry-run", "--hand", "differential8", "--contact-margin", "0.004"]
    for path, extra in ((full, []), (every, ["--log-every", "25"])):
        out = subprocess.run([*base, "--log", str(path), *extra], cwd=ROOT, capture_output=True, text=True)
        assert out.returncode == 0, out.stderr
    a, b = read_csv_log(full), read_csv_log(every)
    assert len(b.rows) < len(a.rows) / 5
    assert [r for r in b.rows] == [r for r in a.rows if r in b.rows]  # a subset, in order, unchanged
    ev = a.columns.index("event")
    events = [r for r in a.rows if r[ev]]
    assert events and all(r in b.rows for r in events)  # contacts by load: none left out
    ph = a.columns.index("phase")
    starts = [r for k, r in enumerate(a.rows) if k == 0 or r[ph] != a.rows[k - 1][ph]]
    assert all(r in b.rows for r in starts)
    assert len(b.rows) <= len(events) + len(starts) + len(a.rows) // 25 + 1


def test_log_every_is_checked_where_it_is_parsed():
    out = subprocess.run([sys.executable, "-m", "bridge", "dry-run", "--log-every", "0"], cwd=ROOT,
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 2 and "--log-every" in out.stderr and "[1, 1000000]" in out.stderr


# ------------------------------------------------------------------ the obstacle on arrays
@pytest.mark.parametrize("name", ["mock25", "differential8"])
def test_the_array_obstacle_blocks_exactly_where_the_public_kinematics_say(name):
    """SimObstacle's fast path (to_joints as one matrix product, the compiled kinematics on kept
    buffers) against the plain one: to_joints per group and sim.kinematics.forward_kinematics_q."""
    from bridge.obstacle import SimObstacle, carried_particles
    from bridge.sources import SimulationSource
    from sim.kinematics import forward_kinematics_q
    from sim.names import HAND_PARTICLES, OBJECT_INDEX
    from sim.scenario import load_scenario

    hand = load_hand(name).with_mock_buses()  # mock25's palm servos never move the spheres here
    jm = JointMap(hand)
    source = SimulationSource(load_scenario(None, []))
    for _ in range(250):  # the fingers around the object
        source.next()
    rng = np.random.default_rng(5)
    base = np.array(list(jm.to_ticks(source.state.q[0]).values()), dtype=float)
    blocked = 0
    for _ in range(40):
        ticks = np.clip(base + rng.integers(-300, 300, len(base)), jm.tick_min, jm.tick_max).astype(float)
        fresh = SimObstacle(jm, source, margin=0.004)  # no blocks held from earlier poses
        got = fresh.block_ticks(jm.ids, ticks)
        q = jm.to_joints(dict(zip(jm.ids, ticks, strict=True)), default=source.state.q[0])
        q[:6] = source.state.q[0, :6]  # the hand at the simulated palm, as the obstacle places it
        spheres = forward_kinematics_q(source.model, q[None, :])[0]
        radii = source.model.radius[0, : len(HAND_PARTICLES)] + source.model.radius[0, OBJECT_INDEX] + 0.004
        gap = np.linalg.norm(spheres - source.state.pos[0, OBJECT_INDEX], axis=1) - radii
        for i, s in enumerate(jm.servos):
            idx = sorted({k for j in s.joints for k in carried_particles(j)})
            inside = bool(idx) and float(np.min(gap[idx])) < -1e-4
            assert (not np.isnan(got[i])) == inside
            assert np.isnan(got[i]) or got[i] == ticks[i]
            blocked += inside
        as_dict = SimObstacle(jm, source, margin=0.004)(
            dict(zip(jm.ids, ticks.astype(int).tolist(), strict=True))
        )
        assert [as_dict[sid] for sid in jm.ids] == [None if np.isnan(b) else int(b) for b in got]
    assert blocked > 0  # the poses did reach into the object


def test_to_joints_array_matches_the_per_group_solution_for_every_shipped_hand():
    rng = np.random.default_rng(11)
    for name in ("mock25", "differential8", "tendon5", "amazinghand_right"):
        jm = JointMap(load_hand(name))
        for _ in range(10):
            ticks = rng.uniform(jm.tick_min, jm.tick_max)
            default = rng.uniform(-0.5, 0.5, len(JOINTS))
            got = jm.to_joints_array(ticks, default)
            s = jm.ticks_to_angles(ticks) - jm.offset
            want = default.copy()
            for g in jm.groups:
                d = default[g.cols]
                want[g.cols] = d + g.pinv @ (s[g.rows] - jm.A[np.ix_(g.rows, g.cols)] @ d)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
            ticks[0] = np.nan  # that servo's group is unknown, the rest is not
            got = jm.to_joints_array(ticks, default)
            g0 = next(g for g in jm.groups if 0 in g.rows)
            assert np.isnan(got[g0.cols]).all()
            others = [c for c in range(len(JOINTS)) if c not in g0.cols]
            assert np.isfinite(got[others]).all()


# ------------------------------------------------------------------ progress
def test_the_progress_line_shows_elapsed_rate_and_memory():
    from bridge.progress import Progress, rss_mb

    class Tty(io.StringIO):
        def isatty(self):
            return True

    out = Tty()
    p = Progress("dry-run", out, interval_s=0)
    time.sleep(0.01)
    p.update(500, 1000, "close")
    p.done()
    text = out.getvalue()
    assert " per s" in text and "RSS" in text and " MB" in text and "s left" in text
    mb = rss_mb()
    assert mb is not None and 1 < mb < 100_000
    if os.path.exists("/proc/self/statm"):
        assert f"RSS {mb:6.1f}"[:9] in text  # about the same figure, read a moment before


def test_a_gzipped_joint_log_drives_the_simulation_as_a_recording(tmp_path):
    """``--motion FILE.csv.gz``: the one CSV reader reads a gzipped log (sim.infra.csvlog)."""
    from sim.infra.paths import config_dir
    from sim.run import simulate
    from sim.scenario import load_scenario

    packed = tmp_path / "grasp.csv.gz"
    packed.write_bytes(gzip.compress((config_dir() / "motion" / "grasp_joints.csv").read_bytes()))
    plain = simulate(load_scenario("default", ["motion.file=grasp_joints.csv"])).metrics[0]
    gz = simulate(load_scenario("default", [f"motion.file={packed}"])).metrics[0]
    assert gz.passed and gz == plain
