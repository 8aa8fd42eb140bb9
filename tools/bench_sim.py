"""Benchmark the simulation on one core: steps/s for one scenario, scenario-steps/s for a batch of 1024.

    .venv/bin/python tools/bench_sim.py [--repeat N] [--batch B] [--profile] [--no-mallopt]

Each figure is the median of ``--repeat`` runs of ``sim.run.simulate`` on the default scenario (its full
duration, metrics included). The batch varies object position, radius and mass over a grid so the
scenarios are in different phases at the same time. Targets: 20,000 steps/s single,
1,000,000 scenario-steps/s batched. ``--profile`` prints where the single-scenario time goes. The
benchmark first asks glibc to keep freed memory for reuse (``sim.memory.keep_freed_memory``, as
``graspbridge sweep`` does); ``--no-mallopt`` measures without it.
"""

from __future__ import annotations

import os

# One core: set before numpy is imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import itertools  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sim.memory import keep_freed_memory  # noqa: E402
from sim.model import build_model  # noqa: E402
from sim.run import simulate  # noqa: E402
from sim.scenario import Scenario, load_scenario, with_overrides  # noqa: E402
from sim.state import initial_state  # noqa: E402
from sim.step import step  # noqa: E402

TARGET_SINGLE = 20_000
TARGET_BATCH = 1_000_000


def batch_scenarios(n: int) -> list[Scenario]:
    """``n`` variations of the default scenario (object x, z, radius and mass)."""
    base = load_scenario("default")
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


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--no-mallopt", action="store_true", help="leave glibc's malloc settings alone")
    args = ap.parse_args(argv)
    tuned = False if args.no_mallopt else keep_freed_memory()
    print(f"glibc keeps freed memory (mallopt): {'yes' if tuned else 'no'}")

    single = [load_scenario("default")]
    steps = single[0].steps
    simulate(single)  # warm up (imports, geometry cache)
    t_single = statistics.median(timed(lambda: simulate(single)) for _ in range(args.repeat))

    model = build_model(single)
    state0 = initial_state(model)

    def raw() -> None:
        s = state0
        for _ in range(steps):
            s = step(model, s)

    t_raw = statistics.median(timed(raw) for _ in range(args.repeat))

    batch = batch_scenarios(args.batch)
    simulate(batch[:8])
    t_batch = statistics.median(timed(lambda: simulate(batch)) for _ in range(max(1, args.repeat // 2)))
    b_steps = max(s.steps for s in batch)

    single_rate = steps / t_single
    batch_rate = args.batch * b_steps / t_batch
    print(
        f"single scenario (B=1): {single_rate:,.0f} steps/s (simulate, with metrics), "
        f"{steps / t_raw:,.0f} steps/s (step() alone)"
    )
    print(f"    target {TARGET_SINGLE:,}: {'met' if single_rate >= TARGET_SINGLE else 'NOT met'}")
    print(f"batch of {args.batch}: {batch_rate:,.0f} scenario-steps/s ({t_batch:.2f} s for {b_steps} steps)")
    print(f"    target {TARGET_BATCH:,}: {'met' if batch_rate >= TARGET_BATCH else 'NOT met'}")

    if args.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.enable()
        simulate(single)
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
