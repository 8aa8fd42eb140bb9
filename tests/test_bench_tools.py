"""The benchmarks in tools/ run and print their figures (no timing is asserted: machines are noisy)."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _load(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_bridge_with_wire_timing_reports_the_wire_maximum():
    bench = _load("bench_bridge")
    lines = []
    code = bench.main(
        ["--protocol", "feetech-sts", "--servos", "3", "--cycles", "5", "--wire-timing", "--json"],
        out=lines.append,
    )
    assert code == 0
    (result,) = json.loads(lines[0])["results"]
    assert result["bytes_ok"] and result["bytes_per_cycle"] == 16 + 12 * 3
    assert 0 < result["wire_max_hz"] and 0 < result["fraction_of_wire_max"]
    assert abs(result["wire_max_hz"] - 1e6 / (10 * (16 + 12 * 3))) < 1e-6
