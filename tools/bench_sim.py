"""Benchmark the simulation on one core: run speed, where the time goes, compile time, CLI start-up.

    .venv/bin/python tools/bench_sim.py [--repeat N] [--batch B] [--duration S] [--json]
                                        [--no-compile] [--no-cli] [--no-mallopt]

On the default scenario (its full duration, or ``--duration`` seconds) it measures, each figure the
median of ``--repeat`` runs in this one process:

- one scenario: steps/s of ``sim.run.simulate`` with metrics (the whole call: model, run, metrics),
  and its split into the compiled run (steps and the metrics accumulated inside it), the steps alone
  (the same compiled steps without the metrics), and Python (building the model and state, turning
  the accumulators into ``Metrics``);
- a batch of ``--batch`` (default 1024) scenarios: scenario-steps/s of ``simulate``, split the same
  way. The batch varies object position, radius and mass over a grid so the scenarios are in
  different phases at once;
- the first compile on a fresh machine: a subprocess with an empty numba cache (``NUMBA_CACHE_DIR``
  in a new temporary directory) compiles everything a run needs (``--no-compile`` skips it);
- a warm ``graspbridge simulate`` (default scenario, no log): wall time of the whole command in a
  subprocess, median of 3 (``--no-cli`` skips it).

Targets: one scenario ≥ 200,000 steps/s, a batch of 1024 ≥ 1,500,000 scenario-steps/s, the first
compile ≤ 15 s, a warm ``simulate`` ≤ 1.0 s. The machines are shared: compare the split and the
ratios, not only the absolute figures. ``--json`` prints one JSON object instead of the text.
Everything runs on one core (thread counts of numba and the numeric libraries set to 1 first).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numba  # noqa: E402

from sim.infra.memory import keep_freed_memory  # noqa: E402
from sim.model import build_model  # noqa: E402
from sim.run import Simulation, compile_simulation  # noqa: E402
from sim.scenario import load_scenario, with_overrides  # noqa: E402
from sim.state import copy_scenario, new_state  # noqa: E402
from sim.step import new_scratch, scenario_step  # noqa: E402

TARGETS = {"single": 200_000.0, "batch": 1_500_000.0, "compile_s": 15.0, "cli_s": 1.0}


@numba.njit(nogil=True, error_model="numpy", _nrt=False)  # not cached: always the current step
def _steps_only(par, s, n, w, steps):
    """The compiled steps of every scenario with nothing else (no metrics): the floor of a run."""
    for b in range(par.shape[0]):
        p = par[b]
        x, y = s, n
        for k in range(steps):
            if k < p.steps:
                scenario_step(p, x, y, b, w, None, None)
            else:
                copy_scenario(x, y, b)
            x, y = y, x


def _batch_scenarios(duration: float | None, batch: int) -> list:
    base = load_scenario("default")
    if duration is not None:
        base = with_overrides(base, {"duration": duration})
    grid = itertools.cycle(
        itertools.product((-0.04, 0.0, 0.04), (0.25, 0.3, 0.35), (0.03, 0.04, 0.05), (0.2, 0.5, 1.0))
    )
    out = []
    for i, (x, z, r, m) in zip(range(batch), grid, strict=False):
        values = {"name": f"b{i}", "object.position": [x, r, z], "object.radius": r, "object.mass": m}
        out.append(with_overrides(base, values))
    return out


def _split(scenarios: list) -> dict[str, float]:
    """Seconds of one simulate() of ``scenarios``, split: python (model, state, metrics objects), run
    (compiled: steps + metrics), steps (compiled steps alone)."""
    t0 = time.perf_counter()
    sim = Simulation(build_model(scenarios))
    t1 = time.perf_counter()
    sim.advance(sim.total_steps)
    t2 = time.perf_counter()
    sim.metrics()
    t3 = time.perf_counter()
    model, total = sim.model, sim.total_steps
    s, n = new_state(model.batch), new_state(model.batch)
    for a, b in zip(s, sim.initial, strict=True):
        a[...] = b
    w = new_scratch()
    t4 = time.perf_counter()
    _steps_only(model.par, s, n, w, total)
    t5 = time.perf_counter()
    return {"total": (t1 - t0) + (t2 - t1) + (t3 - t2), "python": (t1 - t0) + (t3 - t2), "run": t2 - t1,
            "steps": t5 - t4}  # fmt: skip


def _median_split(scenarios: list, repeat: int) -> dict[str, float]:
    runs = [_split(scenarios) for _ in range(repeat)]
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def _cold_compile() -> float:
    code = "from sim.run import compile_simulation; print(compile_simulation())"
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
    return float(out.stdout.strip().splitlines()[-1])


def _cli_wall(repeat: int = 3) -> float:
    cmd = [sys.executable, "-m", "bridge", "simulate"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    subprocess.run(cmd, env=env, capture_output=True, check=True)  # warm: the cache is filled
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, env=env, capture_output=True, check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _verdict(value: float, target: float, *, lower_is_better: bool = False) -> dict:
    met = value <= target if lower_is_better else value >= target
    return {"value": value, "target": target, "met": met}


def main(argv: list[str] | None = None, out: Callable[[str], None] = print) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (median; default 5)")
    ap.add_argument("--batch", type=int, default=1024, help="scenarios in the batch (default 1024)")
    ap.add_argument(
        "--duration", type=float, default=None, help="simulated seconds (default: the scenario's)"
    )
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--no-compile", action="store_true", help="skip the cold-compile measurement")
    ap.add_argument("--no-cli", action="store_true", help="skip the warm `graspbridge simulate` measurement")
    ap.add_argument("--no-mallopt", action="store_true", help="leave glibc's malloc settings alone")
    args = ap.parse_args(argv)
    if args.repeat < 1 or args.batch < 1:
        ap.error("--repeat and --batch must be >= 1")
    if not args.no_mallopt:
        keep_freed_memory()
    single = _batch_scenarios(args.duration, 1)
    batch = _batch_scenarios(args.duration, args.batch)
    t0 = time.perf_counter()
    compile_simulation()  # warm-up: loads the cached code, or compiles it as a first run does
    _split(single)  # and compiles _steps_only
    warmup = time.perf_counter() - t0
    steps = single[0].steps
    one = _median_split(single, args.repeat)
    many = _median_split(batch, args.repeat)
    batch_steps = max(sc.steps for sc in batch)
    result: dict = {
        "steps": steps,
        "batch": args.batch,
        "batch_steps": batch_steps,
        "warmup_s": warmup,
        "single": {k: v for k, v in one.items()},
        "batch_split": {k: v for k, v in many.items()},
        "single_steps_per_s": steps / one["total"],
        "single_steps_only_per_s": steps / one["steps"],
        "batch_scenario_steps_per_s": args.batch * batch_steps / many["total"],
        "batch_steps_only_per_s": args.batch * batch_steps / many["steps"],
    }
    targets = {
        "single": _verdict(result["single_steps_per_s"], TARGETS["single"]),
        "batch": _verdict(result["batch_scenario_steps_per_s"], TARGETS["batch"]),
    }
    if not args.no_compile:
        result["compile_s"] = _cold_compile()
        targets["compile_s"] = _verdict(result["compile_s"], TARGETS["compile_s"], lower_is_better=True)
    if not args.no_cli:
        result["cli_simulate_s"] = _cli_wall()
        targets["cli_s"] = _verdict(result["cli_simulate_s"], TARGETS["cli_s"], lower_is_better=True)
    result["targets"] = targets
    if args.json:
        out(json.dumps(result))
        return 0
    out(f"default scenario, {steps} steps; batch of {args.batch}, {batch_steps} steps; one core")
    out(f"warm-up (cache load{' or compile' if warmup > 1 else ''}): {warmup:.2f} s")
    for label, split, n in (
        ("one scenario", one, steps),
        (f"batch of {args.batch}", many, args.batch * steps),
    ):
        out(
            f"{label}: {n / split['total']:,.0f} steps/s with metrics — of {split['total'] * 1e3:.1f} ms: "
            f"compiled run {split['run'] * 1e3:.1f} ms (steps alone {split['steps'] * 1e3:.1f} ms, metrics "
            f"{max(split['run'] - split['steps'], 0) * 1e3:.1f} ms), Python {split['python'] * 1e3:.1f} ms"
        )
    if "compile_s" in result:
        out(f"first compile, empty cache: {result['compile_s']:.1f} s")
    if "cli_simulate_s" in result:
        out(f"warm `graspbridge simulate`: {result['cli_simulate_s']:.2f} s wall")
    for name, v in targets.items():
        out(f"target {name}: {v['value']:,.2f} vs {v['target']:,} — {'met' if v['met'] else 'MISSED'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
