"""Benchmark the simulation on one core, compiled and numpy backends side by side.

    .venv/bin/python tools/bench_sim.py [--backend both|compiled|numpy] [--repeat N] [--batch B]
                                        [--duration S] [--json] [--profile] [--no-mallopt]

For each backend (``sim.backend``: ``compiled`` is the numba kernel and the default, ``numpy`` the
reference) it measures, on the default scenario (its full duration, or ``--duration`` seconds):

- one scenario: steps/s of ``sim.run.simulate`` (metrics included) and of the backend's ``step()``
  alone (``sim.backend.step_function``), looped over the same number of steps;
- a batch of ``--batch`` (default 1024) scenarios: scenario-steps/s of ``simulate``. The batch varies
  object position, radius and mass over a grid so the scenarios are in different phases at once.

Each figure is the median of ``--repeat`` runs (the batch: of ``max(1, repeat // 2)``); the backends
are timed in turns within each repeat, so the compiled/numpy speed ratios printed at the end are
measured in the same run under the same load. Each backend is warmed up first, untimed; the first
compiled run on a machine (or after ``sim/kernel.py`` changes) JIT-compiles the kernel, about 10 s,
then numba's cache loads it; a first call longer than 1 s is reported. Targets (issue 2), judged on
the compiled backend (the default; on numpy when only numpy is measured): 20,000 steps/s single,
1,000,000 scenario-steps/s for a batch of 1024.

``--json`` prints one JSON object instead of the text: ``backends.<name>`` with ``warmup_s``,
``single_steps_per_s``, ``step_only_steps_per_s``, ``batch_scenario_steps_per_s``, ``batch_s``;
``targets`` (backend, target, value and met for ``single`` and ``batch``); ``ratios`` (compiled/numpy:
``single``, ``step_only``, ``batch``; only when both ran). ``--profile`` prints where one
single-scenario ``simulate`` spends its time, per backend (to stderr with ``--json``). The benchmark
first asks glibc to keep freed memory for reuse (``sim.infra.memory.keep_freed_memory``, as ``graspbridge
sweep`` does); ``--no-mallopt`` measures without it. Everything runs on one core (thread counts of
the numeric libraries and numba are set to 1 before they load).
"""

from __future__ import annotations

import os

# One core: set before numpy and numba are imported.
for _var in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "NUMBA_NUM_THREADS",
):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sim.backend import resolve, step_function  # noqa: E402
from sim.infra.errors import ConfigError  # noqa: E402
from sim.infra.memory import keep_freed_memory  # noqa: E402
from sim.model import build_model  # noqa: E402
from sim.run import simulate  # noqa: E402
from sim.scenario import Scenario, load_scenario, with_overrides  # noqa: E402
from sim.state import initial_state  # noqa: E402

TARGET_SINGLE = 20_000
TARGET_BATCH = 1_000_000
TARGET_BATCH_SIZE = 1024
BACKENDS = ("compiled", "numpy")
SLOW_WARMUP_S = 1.0


def base_scenario(duration: float | None) -> Scenario:
    """The default scenario, with its ``duration`` (s) replaced when given."""
    base = load_scenario("default")
    return base if duration is None else with_overrides(base, {"duration": duration}, where="--duration")


def batch_scenarios(n: int, base: Scenario) -> list[Scenario]:
    """``n`` variations of ``base`` (object x, z, radius and mass)."""
    grid = itertools.product(
        (-0.06, -0.03, 0.0, 0.03, 0.06, 0.09, 0.12, 0.15),  # x
        (0.24, 0.27, 0.30, 0.33),  # z
        (0.025, 0.03, 0.035, 0.04, 0.045, 0.05, 0.055, 0.06),  # radius
        (0.3, 0.5, 1.0, 2.0),  # mass
    )
    out = []
    for i, (x, z, r, m) in enumerate(itertools.islice(itertools.cycle(grid), n)):
        values = {"name": f"bench#{i}", "object.position": [x, r, z], "object.radius": r, "object.mass": m}
        out.append(with_overrides(base, values))
    return out


def timed(fn: Callable[[], object]) -> float:
    """Wall-clock seconds of one call of ``fn``."""
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def chosen_backends(option: str) -> tuple[list[str], list[str]]:
    """(backends to measure, notes): ``both`` measures numpy alone, with a note, when numba is missing.
    Raises ConfigError when a single named backend cannot run."""
    if option != "both":
        return [resolve(option)], []
    try:
        resolve("compiled")
    except ConfigError as exc:
        return ["numpy"], [f"compiled backend skipped: {exc}"]
    return list(BACKENDS), []


def measure(backends: list[str], base: Scenario, batch: list[Scenario], repeat: int) -> dict[str, dict]:
    """Warm up, then time every backend in turns; the figures per backend (see the module docstring).
    ``warmup_s`` is the first ``simulate`` call's time (the compiled kernel's JIT or cache load)."""
    single = [base]
    steps = base.steps
    batch_size, b_steps = len(batch), max(s.steps for s in batch)
    model = build_model(single)
    state0 = initial_state(model)

    def raw(step) -> None:
        s = state0
        for _ in range(steps):
            s = step(model, s)

    warmup = {}
    for name in backends:  # imports, geometry cache, the compiled kernel's JIT or cache load
        warmup[name] = timed(partial(simulate, single, backend=name))
        simulate(batch[:8], backend=name)
        raw(step_function(name))

    times: dict[str, dict[str, list[float]]] = {n: {"single": [], "raw": [], "batch": []} for n in backends}
    for r in range(repeat):
        for name in backends:
            step = step_function(name)
            times[name]["single"].append(timed(partial(simulate, single, backend=name)))
            times[name]["raw"].append(timed(partial(raw, step)))
            if r < max(1, repeat // 2):
                times[name]["batch"].append(timed(partial(simulate, batch, backend=name)))

    out = {}
    for name in backends:
        t_single, t_raw, t_batch = (statistics.median(times[name][k]) for k in ("single", "raw", "batch"))
        out[name] = {
            "warmup_s": warmup[name],
            "single_steps_per_s": steps / t_single,
            "step_only_steps_per_s": steps / t_raw,
            "batch_scenario_steps_per_s": batch_size * b_steps / t_batch,
            "batch_s": t_batch,
        }
    return out


def verdicts(figures: dict[str, dict]) -> dict:
    """The issue-2 targets, judged on the compiled backend (or numpy when it alone was measured)."""
    name = "compiled" if "compiled" in figures else next(iter(figures))
    single = figures[name]["single_steps_per_s"]
    batch = figures[name]["batch_scenario_steps_per_s"]
    return {
        "backend": name,
        "single": {"target": TARGET_SINGLE, "value": single, "met": single >= TARGET_SINGLE},
        "batch": {"target": TARGET_BATCH, "value": batch, "met": batch >= TARGET_BATCH},
    }


def ratios(figures: dict[str, dict]) -> dict[str, float] | None:
    """compiled/numpy speed ratios (single simulate, step alone, batch), or None unless both ran."""
    if not all(n in figures for n in BACKENDS):
        return None
    c, n = figures["compiled"], figures["numpy"]
    keys = {"single": "single_steps_per_s", "step_only": "step_only_steps_per_s"}
    keys["batch"] = "batch_scenario_steps_per_s"
    return {k: c[v] / n[v] for k, v in keys.items()}


def report(result: dict, out: Callable[[str], None]) -> None:
    """The text form of ``result`` (the object ``--json`` prints)."""
    steps, b_steps, size = result["steps"], result["batch_steps"], result["batch"]
    for name, fig in result["backends"].items():
        out(f"{name} backend:")
        out(
            f"    single scenario (B=1, {steps} steps): {fig['single_steps_per_s']:,.0f} steps/s "
            f"(simulate, with metrics), {fig['step_only_steps_per_s']:,.0f} steps/s (step() alone)"
        )
        out(
            f"    batch of {size}: {fig['batch_scenario_steps_per_s']:,.0f} scenario-steps/s "
            f"({fig['batch_s']:.2f} s for {b_steps} steps)"
        )
    tg = result["targets"]
    scope = "" if size == TARGET_BATCH_SIZE else f"; the targets are for a batch of {TARGET_BATCH_SIZE}"
    out(f"targets ({tg['backend']} backend, median of {result['repeat']} runs{scope}):")
    for key, label, unit in (("single", "single", "steps/s"), ("batch", "batch", "scenario-steps/s")):
        v = tg[key]
        out(f"    {label} {v['target']:,} {unit}: {'met' if v['met'] else 'NOT met'} ({v['value']:,.0f})")
    if result["ratios"] is not None:
        r = result["ratios"]
        out(
            f"compiled/numpy speed: single {r['single']:.1f}x (step() alone {r['step_only']:.1f}x), "
            f"batch of {size} {r['batch']:.1f}x"
        )


def profile(backends: list[str], base: Scenario, stream) -> None:
    """cProfile of one single-scenario ``simulate`` per backend, printed to ``stream``."""
    import cProfile
    import pstats

    for name in backends:
        print(f"--- profile: {name} backend, one scenario ---", file=stream)
        prof = cProfile.Profile()
        prof.enable()
        simulate([base], backend=name)
        prof.disable()
        pstats.Stats(prof, stream=stream).sort_stats("tottime").print_stats(25)


def main(argv: list[str] | None = None, out: Callable[[str], None] = print) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="\n".join(__doc__.splitlines()[2:]),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--backend", choices=("both", *BACKENDS), default="both", help="default: both")
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure, median taken (default 5)")
    ap.add_argument(
        "--batch", type=int, default=TARGET_BATCH_SIZE, help="scenarios in the batch (default 1024)"
    )
    ap.add_argument("--duration", type=float, help="simulated seconds per scenario (default: the scenario's)")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the text")
    ap.add_argument("--profile", action="store_true", help="cProfile one single-scenario run per backend")
    ap.add_argument("--no-mallopt", action="store_true", help="leave glibc's malloc settings alone")
    args = ap.parse_args(argv)
    if args.repeat < 1 or args.batch < 1:
        ap.error("--repeat and --batch must be at least 1")
    try:
        backends, notes = chosen_backends(args.backend)
        base = base_scenario(args.duration)
    except ConfigError as exc:
        print(f"bench_sim: {exc}", file=sys.stderr)
        return 2

    tuned = False if args.no_mallopt else keep_freed_memory()
    batch = batch_scenarios(args.batch, base)
    figures = measure(backends, base, batch, args.repeat)
    result = {
        "mallopt": tuned,
        "notes": notes,
        "repeat": args.repeat,
        "batch": args.batch,
        "duration_s": base.duration,
        "steps": base.steps,
        "batch_steps": max(s.steps for s in batch),
        "backends": figures,
        "targets": verdicts(figures),
        "ratios": ratios(figures),
    }
    if args.json:
        out(json.dumps(result))
    else:
        out(f"glibc keeps freed memory (mallopt): {'yes' if tuned else 'no'}")
        for note in notes:
            out(note)
        for name, fig in figures.items():
            if fig["warmup_s"] <= SLOW_WARMUP_S:
                continue
            if name == "compiled":
                out(
                    f"compiled kernel: compiled/loaded in {fig['warmup_s']:.1f} s (first run on this machine)"
                )
            else:
                out(f"{name} backend: first run took {fig['warmup_s']:.1f} s (imports, geometry)")
        report(result, out)
    if args.profile:
        profile(backends, base, sys.stderr if args.json else sys.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
