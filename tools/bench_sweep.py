"""Benchmark ``graspbridge sweep``: scenarios/s on one core against every core, in one run.

    .venv/bin/python tools/bench_sweep.py [--scenarios N] [--chunk N] [--workers N] [--repeat N]
                                          [--duration S] [--dask] [--json]

A sweep of ``--scenarios`` (default 1024) points of the default scenario — object radius, position
and mass and the lift force varied over a grid, so the batch holds every phase — is run through the
same engine as ``graspbridge sweep`` (``sim.sweep`` chunks, ``bridge.commands.sweep`` engines), rows
formatted but not written to disk. Each repeat times, in turn:

- ``one_core``: every chunk in this process (``--workers 1``);
- ``all_cores``: a pool of ``--workers`` processes (default: every usable core) started, run and
  stopped, as one ``graspbridge sweep`` invocation does;
- ``all_cores_warm``: the same pool kept from one repeat to the next (the steady rate of a long
  sweep, without the start of the workers);
- ``dask`` (with ``--dask``): a ``LocalCluster`` of ``--workers`` single-threaded worker processes on
  this machine, warmed up first.

Figures are medians over ``--repeat`` runs (default 5). Each ratio (all cores / one core) is taken
against one-core runs interleaved with it, under the same load: phase 1 alternates one core and the
per-sweep pool, phase 2 one core and the kept pool, phase 3 one core and Dask. The target (issue 8):
on two cores a 1024-scenario sweep, as ``graspbridge sweep`` runs it (``all_cores``), at >= 1.7x the
one-core rate. The machine is shared: the load average before and after is printed, and figures
move from run to run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bridge.commands.sweep import DEFAULT_CHUNK, Engine, local_engine, usable_cores
from sim.infra.memory import keep_freed_memory
from sim.scenario import load_scenario, with_overrides
from sim.sweep import Axis, Grid, SweepSpec, chunks, make_spec, ordered

TARGET_RATIO = 1.7


def axis(key: str, values: list) -> Axis:
    return Axis(key, tuple(values), tuple(str(v) for v in values))


def bench_spec(n: int, duration: float | None) -> SweepSpec:
    """A grid of at least ``n`` points (only the first ``n`` run)."""
    base = load_scenario("default")
    if duration is not None:
        base = with_overrides(base, {"duration": duration}, where="--duration")
    lifts = max(1, math.ceil(n / 128))
    grid = Grid(
        (
            axis("object.radius", [0.02, 0.025, 0.03, 0.035]),
            axis(
                "object.position",
                [[0, 0.04, 0.3], [0.05, 0.04, 0.3], [-0.05, 0.04, 0.25], [0.02, 0.04, 0.35]],
            ),
            axis("object.mass", [0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0]),
            axis("hand.lift_force", [round(8 + 16 * i / max(1, lifts - 1), 3) for i in range(lifts)]),
        )
    )
    return make_spec(base, grid)


def run_sweep(engine: Engine, n: int, chunk: int) -> tuple[float, float]:
    """Run the first ``n`` points through ``engine``: (wall seconds, CPU seconds its workers spent)."""
    t0 = time.perf_counter()
    cpu = sum(r.cpu_seconds for r in ordered(engine.submit, chunks(n, chunk), engine.window))
    return time.perf_counter() - t0, cpu


def cold_pool(spec: SweepSpec, workers: int, n: int, chunk: int) -> tuple[float, float]:
    t0 = time.perf_counter()
    engine = local_engine(spec, workers)
    try:
        _, cpu = run_sweep(engine, n, chunk)
    finally:
        engine.close(False)
    return time.perf_counter() - t0, cpu


def dask_engine_on_local_cluster(spec: SweepSpec, workers: int):
    from distributed import LocalCluster

    from bridge.commands.sweep import dask_engine

    cluster = LocalCluster(
        n_workers=workers, processes=True, threads_per_worker=1, dashboard_address=None, host="127.0.0.1"
    )
    return cluster, dask_engine(spec, cluster.scheduler_address)


def load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "?"


def main(argv: list[str] | None = None, out: Callable[[str], None] = print) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", type=int, default=1024, help="points in the sweep (default 1024)")
    ap.add_argument(
        "--chunk",
        type=int,
        default=DEFAULT_CHUNK,
        help=f"scenarios per chunk (default {DEFAULT_CHUNK}: the CLI's)",
    )
    ap.add_argument("--workers", type=int, default=None, help="processes (default: every usable core)")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per figure (default 5)")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds (default: 6)")
    ap.add_argument("--dask", action="store_true", help="also time a Dask LocalCluster")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    workers = args.workers or usable_cores()
    n, chunk = args.scenarios, args.chunk
    keep_freed_memory()
    load_before = load()
    spec = bench_spec(n, args.duration)
    one = local_engine(spec, 1)
    run_sweep(one, min(n, chunk), chunk)  # warm up: kernel loaded, caches primed
    repeat = max(1, args.repeat)
    times: dict[str, list[float]] = {"one_core": [], "all_cores": [], "all_cores_warm": []}
    cores: dict[str, list[float]] = {k: [] for k in times}  # CPU time of the chunks / wall time

    def timed(key: str, run: Callable[[], tuple[float, float]], into: list[float] | None = None) -> None:
        wall, cpu = run()
        (times[key] if into is None else into).append(wall)
        cores[key].append(cpu / wall)

    baseline: dict[str, list[float]] = {"all_cores": [], "all_cores_warm": []}  # one core, same phase
    # Phase 1, as `graspbridge sweep` runs: a pool started and stopped per sweep. No other thread may
    # be alive here, or the pool would start its workers by forkserver instead of fork (see
    # bridge.commands.sweep._mp_context); so the kept pool of phase 2 comes after.
    for _ in range(repeat):
        timed("one_core", lambda: run_sweep(one, n, chunk), baseline["all_cores"])
        timed("all_cores", lambda: cold_pool(spec, workers, n, chunk))
    # Phase 2: one pool kept across sweeps (the steady rate of a long sweep).
    warm = local_engine(spec, workers)
    try:
        run_sweep(warm, n, chunk)  # warm up the kept pool
        for _ in range(repeat):
            timed("one_core", lambda: run_sweep(one, n, chunk), baseline["all_cores_warm"])
            timed("all_cores_warm", lambda: run_sweep(warm, n, chunk))
    finally:
        warm.close(False)
    if args.dask:
        # After the local figures: a cluster's threads in this process would make the per-sweep pool
        # start its workers by forkserver instead of fork (see bridge.commands.sweep._mp_context).
        cluster, dask = dask_engine_on_local_cluster(spec, workers)
        times["dask"], baseline["dask"], cores["dask"] = [], [], []
        try:
            run_sweep(dask, n, chunk)  # warm up: the workers import and load the kernel
            for _ in range(repeat):
                timed("one_core", lambda: run_sweep(one, n, chunk), baseline["dask"])
                timed("dask", lambda: run_sweep(dask, n, chunk))
        finally:
            dask.close(False)
            cluster.close()
    times["one_core"] = [t for runs in baseline.values() for t in runs]
    rates = {k: n / statistics.median(v) for k, v in times.items()}
    # each ratio against the one-core runs interleaved with it (same phase, same load)
    ratios = {k: statistics.median(baseline[k]) / statistics.median(times[k]) for k in baseline}
    result = {
        "scenarios": n,
        "chunk": chunk,
        "workers": workers,
        "usable_cores": usable_cores(),
        "steps_per_scenario": spec.base.steps,
        "repeat": repeat,
        "scenarios_per_s": rates,
        "seconds": {k: sorted(v) for k, v in times.items()},
        "ratios": ratios,
        "cores_used": {k: statistics.median(v) for k, v in cores.items()},
        "target": {
            "ratio": TARGET_RATIO,
            "value": ratios["all_cores"],
            "met": ratios["all_cores"] >= TARGET_RATIO,
        },
        "load_average": {"before": load_before, "after": load()},
    }
    if args.json:
        out(json.dumps(result))
        return 0
    out(
        f"sweep of {n} scenarios ({spec.base.steps} steps each), chunks of {chunk}, {workers} workers, "
        f"median of {result['repeat']}"
    )
    out(f"load average before {load_before}, after {result['load_average']['after']} (a shared machine)")
    labels = {
        "one_core": "one core (--workers 1)",
        "all_cores": f"{workers} workers, started per sweep",
        "all_cores_warm": f"{workers} workers, kept warm",
        "dask": f"Dask LocalCluster, {workers} workers",
    }
    for key, rate in rates.items():
        ratio = f"  {ratios[key]:.2f}x one core" if key in ratios else ""
        used = result["cores_used"][key]
        out(f"  {labels[key]:<34} {rate:10,.0f} scenarios/s  {used:4.2f} cores busy{ratio}")
    verdict = "met" if result["target"]["met"] else "NOT met"
    out(f"target: {workers} workers >= {TARGET_RATIO}x one core, as a sweep runs them: {verdict}")
    out("(cores busy: the chunks' CPU time over the wall time; below the worker count, the machine's")
    out(" other jobs held the cores, and the ratio measures the machine, not the sweep)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
