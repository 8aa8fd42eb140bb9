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
    # a drive cycle: sync write of 3 goals + sync read of 3 present blocks (56..61, 6 bytes)
    assert result["bytes_ok"] and result["bytes_per_cycle"] == 16 + 16 * 3
    assert 0 < result["wire_max_hz"] and 0 < result["fraction_of_wire_max"]
    assert abs(result["wire_max_hz"] - 1e6 / (10 * (16 + 16 * 3))) < 1e-6


def test_bench_sim_splits_the_time_and_judges_the_targets():
    bench = _load("bench_sim")
    lines = []
    argv = ["--repeat", "1", "--batch", "8", "--duration", "0.2", "--json", "--no-compile", "--no-cli"]
    assert bench.main(argv, out=lines.append) == 0
    assert len(lines) == 1  # --json: one object, nothing else
    result = json.loads(lines[0])
    assert result["steps"] == 20 and result["batch_steps"] == 20 and result["batch"] == 8
    for split in (result["single"], result["batch_split"]):
        assert split["total"] > 0 and split["run"] > 0 and split["steps"] > 0 and split["python"] > 0
        assert abs(split["total"] - split["run"] - split["python"]) < 1e-9
    assert result["single_steps_per_s"] == 20 / result["single"]["total"]
    assert result["batch_scenario_steps_per_s"] == 8 * 20 / result["batch_split"]["total"]
    targets = result["targets"]
    assert set(targets) == {"single", "batch"}  # the subprocess figures were skipped
    assert targets["single"]["target"] == 200_000 and targets["batch"]["target"] == 1_500_000
    assert targets["single"]["met"] == (result["single_steps_per_s"] >= 200_000)


def test_bench_sim_text_report_names_the_split_and_the_verdicts():
    bench = _load("bench_sim")
    lines = []
    argv = ["--repeat", "1", "--batch", "4", "--duration", "0.1", "--no-compile", "--no-cli"]
    assert bench.main(argv, out=lines.append) == 0
    text = "\n".join(lines)
    assert "steps/s with metrics" in text and "steps alone" in text and "Python" in text
    assert "target single" in text and "target batch" in text and "compile" not in text.split("target")[-1]


def test_bench_long_reads_memory_after_the_warm_up_and_at_the_end():
    bench = _load("bench_long")
    lines = []
    argv = ["--cycles", "400", "--warm-up", "100", "--parts", "dry-run,replay", "--rate-cycles", "150",
            "--repeat", "1", "--log", "gz", "--json"]  # fmt: skip
    assert bench.main(argv, out=lines.append) == 0
    result = json.loads(lines[0])
    for part in ("dry-run", "replay"):
        m = result["memory"][part]
        assert m["stopped_by"] == "end" and m["cycles"] >= 400
        assert m["rss_warm_up_mb"] > 0  # each figure is rounded on its own: the difference to 0.1 MB
        assert abs(m["grew_mb"] - (m["rss_end_mb"] - m["rss_warm_up_mb"])) <= 0.1 + 1e-9
    rates = result["dry_run_cycles_per_s"]
    assert set(rates) == {"csv log", "gzipped log", "csv, 1 row in 10", "no log"}
    assert all(r["wall"] > 0 and r["cpu"] > 0 for r in rates.values())


def test_envelope_tables_say_which_grasp_lifts_which_ball(capsys, tmp_path):
    env = _load("envelope")
    argv = ["--grasp", "power,auto", "--radius", "1,4", "--mass", "0.1,3", "--plot", str(tmp_path / "e.png")]
    assert env.main(argv) == 0
    out = capsys.readouterr().out
    power, auto = out.split("\n\n")[:2]
    # the power grasp misses a 1 cm ball, auto pinches it; 3 kg (29.4 N) is over the 25 N max_force
    assert "| 1 cm | not grasped | not grasped |" in power
    assert "| 4 cm | lifted | too heavy |" in power
    assert "| 1 cm | lifted | too heavy |" in auto
    assert (tmp_path / "e.png").stat().st_size > 1000
