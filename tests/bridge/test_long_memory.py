"""Hours, not seconds (issue 15): a long run's memory stays flat. Measured in this process (its
resident memory after a warm-up of 6,000 cycles and at the end), not by wall time.

Both runs are ``tools/bench_long.py``'s, with a gzipped drive log: a 100,000-cycle dry-run of
``mock25`` in virtual time (17 minutes of a 100 Hz drive), and a 30,000-cycle drive of ``sim25``
(25 XL330) through the real SDK on ``graspbridge emulate``'s pty, the emulator in a process of its
own (its memory stands for the hardware's; a stale limit of 2 s, not 0.1 s, so that a stall of a
busy machine does not stop a run that measures memory). Before issue 15 the dry-run grew by about 2.2 KB a
cycle (the mock's record of every write, every cycle's time): some 200 MB over this run.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GOAL_MB = 10.0


def _bench():
    spec = importlib.util.spec_from_file_location("bench_long", ROOT / "tools" / "bench_long.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.timeout(900)  # about 2-3 minutes on a quiet 2-core machine (see the README's figures)
def test_a_100000_cycle_dry_run_keeps_its_memory_flat(tmp_path):
    got = _bench().part_dry_run(100_000, 6000, tmp_path, ".gz")
    assert got["stopped_by"] == "end" and got["cycles"] == 100_000
    assert got["grew_mb"] is not None and got["grew_mb"] < GOAL_MB, got


@pytest.mark.slow
@pytest.mark.timeout(900)  # about 1.5-2 minutes: the emulator answers some 300-400 cycles/s here
def test_a_30000_cycle_drive_on_the_emulator_keeps_its_memory_flat(tmp_path):
    got = _bench().part_drive(30_000, 6000, tmp_path, ".gz")
    assert got["stopped_by"] == "end" and got["cycles"] == 30_000
    assert got["grew_mb"] is not None and got["grew_mb"] < GOAL_MB, got
