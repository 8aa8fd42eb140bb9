#!/usr/bin/env python3
"""Long runs: is memory flat, and how fast is a dry-run? In one go, each part in a fresh process.

    tools/bench_long.py [--cycles N] [--warm-up N] [--parts dry-run,drive,replay] [--log csv|gz]
                        [--repeat N] [--rate-cycles N] [--json]

Memory. Each part runs --cycles trajectory cycles (default 100,000: 17 minutes of a 100 Hz drive)
in a process of its own, with its log, and reads the process's resident memory (RSS, from
``/proc/self/statm``) after --warm-up cycles (default 6,000) and at the end; the goal is that the
two differ by under 10 MB. The parts:

- ``dry-run``: the default scenario (its duration stretched to the cycles) on ``mock25``, in virtual
  time, built as ``graspbridge dry-run`` builds it (mock buses with the simulated object, no write
  history), with a drive log;
- ``drive``: the same simulation driving ``sim25`` (25 XL330, Protocol 2.0) through the real SDK on
  ``graspbridge emulate``'s pseudo-terminal (the emulator in a process of its own: its memory is
  the hardware's, not the bridge's), as fast as the emulator answers, with a drive log;
- ``replay``: a 6,000-row drive log (written first by a dry-run; fewer for a shorter run) replayed
  on mock buses in virtual time at the speed that makes it last the cycles (so the input is the
  same size for any length: what is measured is the run, not the log it reads).

Speed. The dry-run's rate in virtual time, cycles per second of the whole drive loop (simulation
step, obstacle, limits, mock bus, log row): the median of --repeat runs of --rate-cycles cycles,
with a CSV log, a gzipped one, one row in ten, and none (goal: 5,000 cycles/s for mock25).

The machine is shared: rates are medians of one run of the tool; compare them with each other.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

GOAL_MB = 10.0
GOAL_RATE = 5000.0
PARTS = ("dry-run", "drive", "replay")


def rss_mb() -> float:
    with open("/proc/self/statm", "rb") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


class MemoryProbe:
    """A ``Progress`` stand-in for the drive loop: the RSS at the first trajectory cycle past
    ``warm_up`` (the start ramp's cycles come first), and at the end (``done``)."""

    def __init__(self, warm_up: int):
        self.warm_up = warm_up
        self.at_warm_up: float | None = None
        self.at_end: float | None = None
        self.cycles = 0
        self._ramp = 0
        self.t0: float | None = None

    def update(self, cycle: int, total, phase: str = "", seconds_per_cycle: float = 0.0) -> None:
        if self.t0 is None:
            self.t0 = time.perf_counter()  # the run's own time: from its first cycle
        if phase == "ramp":
            self._ramp = cycle
            return
        self.cycles = cycle - self._ramp
        if self.at_warm_up is None and self.cycles >= self.warm_up:
            self.at_warm_up = rss_mb()

    def done(self) -> None:
        self.at_end = rss_mb()
        self.seconds = time.perf_counter() - (self.t0 or time.perf_counter())


def _log(path: Path, hand, every: int = 1):
    from bridge.drivelog import DriveLogWriter

    if path.suffix == ".gz":
        from bridge.formats.gzlog import GzipCsvLogWriter

        def gz(cols, meta):
            return GzipCsvLogWriter(path, cols, meta, what="drive log")

        return DriveLogWriter(
            path, hand.ids, {}, measured_joints=hand.mapped_joints, make_writer=gz, every=every
        )
    return DriveLogWriter(path, hand.ids, {}, measured_joints=hand.mapped_joints, lazy=True, every=every)


def dry_run_driver(cycles: int, log_path: Path | None, progress=None, every: int = 1, hand_name="mock25"):
    """A dry-run as ``graspbridge dry-run`` builds it: (driver, log)."""
    from bridge.buses.mock import ManualClock
    from bridge.drive import DriveConfig, Driver, bus_for
    from bridge.handfile import load_hand
    from bridge.jointmap import JointMap
    from bridge.obstacle import SimObstacle
    from bridge.sources import SimulationSource
    from sim.scenario import load_scenario

    hand = load_hand(hand_name).with_mock_buses()
    source = SimulationSource(load_scenario(None, [f"duration={cycles / 100:.2f}"]))
    obstacle = SimObstacle(JointMap(hand), source)
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock, obstacle=obstacle, history=0) for n in hand.buses}
    log = _log(log_path, hand, every) if log_path is not None else None
    driver = Driver(hand, buses, source, config=DriveConfig(), log=log, progress=progress,
                    clock=clock, sleep=clock.advance)  # fmt: skip
    return driver, log


def _run(driver, log) -> None:
    try:
        driver.run()
    finally:
        if log is not None:
            log.close()


def part_dry_run(cycles: int, warm_up: int, folder: Path, suffix: str) -> dict:
    probe = MemoryProbe(warm_up)
    driver, log = dry_run_driver(cycles, folder / f"dry-run.csv{suffix}", probe)
    _run(driver, log)
    return _figures(probe, driver.result)


def part_drive(cycles: int, warm_up: int, folder: Path, suffix: str) -> dict:
    from bridge.drive import DriveConfig, Driver, bus_for
    from bridge.handfile import load_hand
    from bridge.sources import SimulationSource
    from sim.scenario import load_scenario

    emulator = subprocess.Popen(
        [sys.executable, "-m", "bridge", "emulate", "--hand", "sim25"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        cwd=ROOT,
    )
    try:
        port = emulator.stdout.readline().split()[0]  # type: ignore[union-attr]
        hand = load_hand("sim25").with_port(port)
        buses = {n: bus_for(hand, n) for n in hand.buses}
        source = SimulationSource(load_scenario(None, [f"duration={cycles / 100:.2f}"]))
        probe = MemoryProbe(warm_up)
        log = _log(folder / f"drive.csv{suffix}", hand)
        # stale_limit_s: what is measured is memory over a long run on a shared machine, where the
        # emulator's process may go unscheduled for longer than the drive's 0.1 s rule (which stops
        # the run, as it must on hardware; the drive's own tests hold it)
        config = DriveConfig(realtime=False, stale_limit_s=2.0)
        driver = Driver(hand, buses, source, config=config, log=log, progress=probe)
        _run(driver, log)
    finally:
        emulator.terminate()
        emulator.wait(10)
    return _figures(probe, driver.result)


def part_replay(cycles: int, warm_up: int, folder: Path, suffix: str) -> dict:
    from bridge.buses.mock import ManualClock
    from bridge.drive import DriveConfig, Driver, bus_for
    from bridge.drivelog import read_targets
    from bridge.handfile import load_hand
    from bridge.sources import ReplaySource

    recorded = folder / "recorded.csv"
    driver, log = dry_run_driver(min(6000, cycles), recorded)  # the input: 6,000 cycles and the ramp
    _run(driver, log)
    hand = load_hand("mock25").with_mock_buses()
    targets = read_targets(recorded, needed_joints=hand.mapped_joints)
    duration = float(targets.t[-1])
    source = ReplaySource(targets, 0.01, speed=duration / (cycles * 0.01))
    clock = ManualClock()
    buses = {n: bus_for(hand, n, clock=clock) for n in hand.buses}
    probe = MemoryProbe(warm_up)
    log = _log(folder / f"replay.csv{suffix}", hand)
    driver = Driver(hand, buses, source, config=DriveConfig(), log=log, progress=probe,
                    clock=clock, sleep=clock.advance)  # fmt: skip
    _run(driver, log)
    return _figures(probe, driver.result)


def _figures(probe: MemoryProbe, result) -> dict:
    grew = None if probe.at_warm_up is None else probe.at_end - probe.at_warm_up  # type: ignore[operator]
    return {
        "cycles": result.cycles,
        "ramp_cycles": result.ramp_cycles,
        "stopped_by": result.stopped_by,
        "rss_warm_up_mb": None if probe.at_warm_up is None else round(probe.at_warm_up, 1),
        "rss_end_mb": round(probe.at_end, 1),  # type: ignore[arg-type]
        "grew_mb": None if grew is None else round(grew, 1),
        "seconds": round(probe.seconds, 1),
        "cycles_per_s": round((result.cycles + result.ramp_cycles) / probe.seconds, 1),
    }


PART_RUNNERS: dict[str, Callable[..., dict]] = {
    "dry-run": part_dry_run,
    "drive": part_drive,
    "replay": part_replay,
}


def dry_run_rates(cycles: int, repeat: int, folder: Path) -> dict[str, float]:
    """Median cycles/s of the dry-run loop, per kind of log."""
    kinds = {"csv log": (".csv", 1), "gzipped log": (".csv.gz", 1), "csv, 1 row in 10": (".csv", 10),
             "no log": (None, 1)}  # fmt: skip
    rates: dict[str, list[tuple[float, float]]] = {k: [] for k in kinds}
    dry_run_driver(200, None)[0].run()  # warm: numba's cache loaded, imports done
    for r in range(repeat):
        for name, (suffix, every) in kinds.items():
            path = None if suffix is None else folder / f"rate-{r}-{every}{suffix}"
            driver, log = dry_run_driver(cycles, path, every=every)
            t, cpu = time.perf_counter(), time.process_time()
            _run(driver, log)
            seconds, cpu = time.perf_counter() - t, time.process_time() - cpu
            n = driver.result.cycles + driver.result.ramp_cycles
            rates[name].append((n / seconds, n / cpu))
    return {
        k: {
            "wall": round(statistics.median(w for w, _ in v), 1),
            "cpu": round(statistics.median(c for _, c in v), 1),
        }
        for k, v in rates.items()
    }


def main(argv: list[str] | None = None, out: Callable[[str], None] = print) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cycles", type=int, default=100_000, help="trajectory cycles of each memory run")
    p.add_argument("--warm-up", type=int, default=6000, help="cycles before the first RSS reading")
    p.add_argument("--parts", default=",".join(PARTS), help="which memory runs: dry-run,drive,replay")
    p.add_argument("--log", choices=("csv", "gz"), default="csv", help="the memory runs' log format")
    p.add_argument("--rate-cycles", type=int, default=3000, help="cycles of each dry-run rate run")
    p.add_argument("--repeat", type=int, default=3, help="rate runs per kind of log (median)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--part", choices=PARTS, help=argparse.SUPPRESS)  # one part, in this process
    args = p.parse_args(argv)
    suffix = ".gz" if args.log == "gz" else ""
    with tempfile.TemporaryDirectory(prefix="bench_long-") as tmp:
        folder = Path(tmp)
        if args.part:  # the child: one part, its figures as JSON on the last line
            print(json.dumps(PART_RUNNERS[args.part](args.cycles, args.warm_up, folder, suffix)))
            return 0
        parts = [x for x in args.parts.split(",") if x]
        unknown = [x for x in parts if x not in PARTS]
        if unknown:
            p.error(f"unknown part {unknown[0]!r}; parts: {', '.join(PARTS)}")
        memory = {}
        for part in parts:
            cmd = [sys.executable, __file__, "--part", part, "--cycles", str(args.cycles),
                   "--warm-up", str(args.warm_up), "--log", args.log]  # fmt: skip
            done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            if done.returncode != 0:
                out(f"{part}: failed ({done.returncode}): {done.stderr.strip()[-2000:]}")
                return 1
            memory[part] = json.loads(done.stdout.strip().splitlines()[-1])
        rates = dry_run_rates(args.rate_cycles, args.repeat, folder) if args.repeat > 0 else {}
    result = {"cycles": args.cycles, "warm_up": args.warm_up, "log": args.log, "memory": memory,
              "dry_run_cycles_per_s": rates, "goal_mb": GOAL_MB, "goal_cycles_per_s": GOAL_RATE}  # fmt: skip
    if args.json:
        out(json.dumps(result))
        return 0
    out(f"memory: RSS after {args.warm_up:,} cycles and after {args.cycles:,} (log: {args.log}); "
        f"goal: within {GOAL_MB:g} MB")  # fmt: skip
    for part, m in memory.items():
        grew = m["grew_mb"]
        verdict = "-" if grew is None else ("ok" if abs(grew) <= GOAL_MB else "MISSED")
        out(f"  {part:<8} {m['rss_warm_up_mb']} MB -> {m['rss_end_mb']} MB  ({grew:+} MB, {verdict}); "
            f"{m['cycles']:,} cycles in {m['seconds']} s, {m['cycles_per_s']:,} cycles/s")  # fmt: skip
    if rates:
        out(f"dry-run of mock25 in virtual time, median of {args.repeat} x {args.rate_cycles:,} cycles "
            f"(goal {GOAL_RATE:,.0f} cycles/s):")  # fmt: skip
        out("  (per second of wall time, and per second of this process's CPU time: on a shared machine the")
        out("  second is the steadier figure)")
        for name, rate in rates.items():
            out(f"  {name:<18} {rate['wall']:7,.0f} cycles/s wall  {rate['cpu']:7,.0f} cycles/s CPU  "
                f"({1e6 / rate['cpu']:5.0f} us CPU a cycle)")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
