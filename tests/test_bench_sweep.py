"""tools/bench_sweep.py runs and reports its figures and ratios (no timing is asserted: noisy machines)."""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _load():
    spec = importlib.util.spec_from_file_location("bench_sweep", ROOT / "tools" / "bench_sweep.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_sweep_measures_one_core_and_every_core_in_one_run():
    bench = _load()
    lines = []
    argv = ["--scenarios", "8", "--chunk", "2", "--workers", "2", "--repeat", "2", "--duration", "0.1"]
    assert bench.main([*argv, "--json"], out=lines.append) == 0
    assert len(lines) == 1
    r = json.loads(lines[0])
    assert (r["scenarios"], r["chunk"], r["workers"], r["steps_per_scenario"]) == (8, 2, 2, 10)
    assert set(r["scenarios_per_s"]) == {"one_core", "all_cores", "all_cores_warm"}
    assert all(v > 0 for v in r["scenarios_per_s"].values())
    assert len(r["seconds"]["one_core"]) == 4 and len(r["seconds"]["all_cores"]) == 2
    assert set(r["ratios"]) == {"all_cores", "all_cores_warm"} and all(v > 0 for v in r["ratios"].values())
    assert all(v > 0 for v in r["cores_used"].values())
    assert r["target"]["ratio"] == 1.7 and r["target"]["value"] == r["ratios"]["all_cores"]
    assert r["target"]["met"] == (r["ratios"]["all_cores"] >= 1.7)


def test_bench_sweep_text_report_names_the_target_and_the_load():
    bench = _load()
    lines = []
    argv = ["--scenarios", "4", "--chunk", "2", "--workers", "2", "--repeat", "1", "--duration", "0.1"]
    assert bench.main(argv, out=lines.append) == 0
    text = "\n".join(lines)
    assert "load average before" in text and "scenarios/s" in text and "x one core" in text
    assert "target: 2 workers >= 1.7x one core" in text


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_bench_sweep_times_dask_too():
    pytest.importorskip("distributed")
    bench = _load()
    lines = []
    argv = ["--scenarios", "4", "--chunk", "2", "--workers", "2", "--repeat", "1", "--duration", "0.1"]
    assert bench.main([*argv, "--dask", "--json"], out=lines.append) == 0
    r = json.loads(lines[0])
    assert r["scenarios_per_s"]["dask"] > 0 and r["ratios"]["dask"] > 0
