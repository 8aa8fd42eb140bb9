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


def test_bench_sim_measures_both_backends_and_judges_the_targets():
    bench = _load("bench_sim")
    lines = []
    code = bench.main(["--repeat", "1", "--batch", "8", "--duration", "0.2", "--json"], out=lines.append)
    assert code == 0
    assert len(lines) == 1  # --json: one object, nothing else
    result = json.loads(lines[0])
    assert result["steps"] == 20 and result["batch_steps"] == 20 and result["batch"] == 8
    assert set(result["backends"]) == {"compiled", "numpy"}
    for figures in result["backends"].values():
        for key in ("single_steps_per_s", "step_only_steps_per_s", "batch_scenario_steps_per_s", "batch_s"):
            assert figures[key] > 0, key
        assert figures["warmup_s"] >= 0
    targets = result["targets"]
    assert targets["backend"] == "compiled"
    compiled = result["backends"]["compiled"]
    assert targets["single"]["target"] == 20_000 and targets["batch"]["target"] == 1_000_000
    assert targets["single"]["value"] == compiled["single_steps_per_s"]
    assert targets["batch"]["value"] == compiled["batch_scenario_steps_per_s"]
    assert targets["single"]["met"] == (targets["single"]["value"] >= 20_000)
    assert targets["batch"]["met"] == (targets["batch"]["value"] >= 1_000_000)
    ratios, numpy_ = result["ratios"], result["backends"]["numpy"]
    assert ratios["single"] == compiled["single_steps_per_s"] / numpy_["single_steps_per_s"]
    assert ratios["batch"] == compiled["batch_scenario_steps_per_s"] / numpy_["batch_scenario_steps_per_s"]


def test_bench_sim_text_report_for_one_backend_has_figures_and_verdicts_but_no_ratio():
    bench = _load("bench_sim")
    lines = []
    code = bench.main(
        ["--backend", "numpy", "--repeat", "1", "--batch", "4", "--duration", "0.1"], out=lines.append
    )
    assert code == 0
    text = "\n".join(lines)
    assert "numpy backend:" in text and "compiled backend:" not in text
    assert "targets (numpy backend" in text and "steps/s" in text
    assert "compiled/numpy" not in text
