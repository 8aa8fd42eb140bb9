"""Arguments and steps the hardware commands share (not a subcommand: the name starts with _)."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from sim.infra.errors import ConfigError

MAX_RATE_HZ = 1000.0  # a 5-servo bus at 1 Mbaud manages about 1 kHz; a faster rate only piles up lateness
MAX_CONTACT_MARGIN_M = 0.1
MAX_LOG_EVERY = 1_000_000


def number_in(
    lo: float, hi: float, *, unit: str = "", lo_open: bool = False, what: str = "a number"
) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in [lo, hi] (or (lo, hi] with ``lo_open``); the message
    states the range."""
    left = "(" if lo_open else "["
    span = f"{left}{lo:g}, {hi:g}]" + (f" {unit}" if unit else "")

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what} in {span}, got {text!r}") from None
        ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {what} in {span}, got {text}")
        return value

    parse.__name__ = what  # argparse names the type in its own messages
    return parse


def positive_int(what: str, hi: int) -> Callable[[str], int]:
    """An argparse ``type``: a whole number in [1, hi]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what} (a whole number), got {text!r}") from None
        if not 1 <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be {what} in [1, {hi}], got {value}")
        return value

    parse.__name__ = what
    return parse


BAUD = positive_int("a baud rate", 12_000_000)


def prepare_simulation(scenario=None, *, sensed: bool = False) -> None:
    """Before a command simulates: when this is the first run on the machine (numba's cache has no
    compiled simulation yet; a run following a recording, and one that drives a hand and takes back
    what it senses (``sensed``), have their own), say on stderr that it is being compiled, and how
    long that took."""
    from sim.run import compile_simulation, needs_compile

    motion = scenario is not None and scenario.motion.file is not None
    if needs_compile(motion, sensed):
        what = "the simulation" + (" with a recording" if motion else "")
        print(
            f"graspbridge: compiling {what} (first run on this machine, about 15-20 s; cached after)",
            file=sys.stderr,
            flush=True,
        )
        seconds = compile_simulation(motion, sensed)
        print(f"graspbridge: compiled in {seconds:.1f} s", file=sys.stderr)


def add_hand(p: argparse.ArgumentParser, *, required: bool, default: str | None = None) -> None:
    p.add_argument(
        "--hand",
        metavar="FILE",
        required=required,
        default=default,
        help="hand file (a path, or a shipped name: mock25, sim25, differential8, tendon5)"
        + (f"; default {default}" if default else ""),
    )


def add_scenario(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--scenario",
        metavar="FILE",
        default=None,
        help="scenario YAML file or shipped name (default: default)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override a scenario key, e.g. --set object.mass=2 (repeatable)",
    )


def add_motion(p: argparse.ArgumentParser, *, live: bool) -> None:
    p.add_argument(
        "--motion",
        metavar="FILE",
        default=None,
        help="follow a recorded hand instead of the planner: a joint CSV, MediaPipe landmarks (.json, "
        ".jsonl, .csv) or a .bvh (the scenario's motion.file)"
        + ("; - reads a live landmark stream, one JSON frame per line, from stdin" if live else ""),
    )


def load_run_scenario(args: argparse.Namespace):
    """The scenario of a simulating command: ``--scenario``, its ``--set`` overrides, then ``--motion``."""
    from sim.infra.errors import ConfigError
    from sim.scenario import load_scenario, with_overrides

    scenario = load_scenario(args.scenario, args.overrides)
    motion = getattr(args, "motion", None)
    if motion is not None:
        if not motion:
            raise ConfigError("expected a file name, or - for stdin", key="--motion")
        scenario = with_overrides(scenario, {"motion.file": motion}, where="--motion")
    return scenario


def live_source(scenario, args: argparse.Namespace):
    """The simulation a command drives: following a live stream on stdin (``motion.file: -``, which
    needs ``--yes`` where the command would ask), or the scenario's planner or recording."""
    from bridge.sources import SimulationSource
    from sim.model import LIVE, scenario_geometry

    if scenario.motion.file != LIVE:
        source = SimulationSource(scenario)
        warn_recording(source.model)
        return source
    from sim.infra.errors import ConfigError
    from sim.motion.stream import LandmarkStream

    if hasattr(args, "yes") and not args.yes:
        raise ConfigError(
            "a live stream is read from stdin, so nothing can be asked there: pass --yes", key="--motion"
        )
    stream = LandmarkStream(sys.stdin, scenario_geometry(scenario), scenario.motion, scenario.dt)
    print("graspbridge: waiting for the first frame on stdin", file=sys.stderr, flush=True)
    return SimulationSource(scenario, stream)


def warn_recording(model) -> None:
    """What reading the run's recording found that the run goes on with, on stderr."""
    for w in model.motion_warnings:
        print(f"graspbridge: warning: {w}", file=sys.stderr)


def add_port(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--port",
        metavar="PORT",
        default=None,
        help="serial port for the hand's bus (a device, a pty path, or a pyserial URL)",
    )
    p.add_argument(
        "--baud", metavar="B", type=BAUD, default=None, help="baud rate (default: the hand file's)"
    )
    p.add_argument(
        "--bus",
        metavar="NAME",
        default=None,
        help="which of the hand's buses --port/--baud replace (needed if it has several)",
    )


def add_drive_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--log",
        metavar="FILE.csv",
        default=None,
        help="drive log, one row per cycle, plus FILE.meta.json (default: a new file under runs/); "
        "FILE.csv.gz is gzipped as it goes (readable after a kill); FILE.mcap writes ROS 2 messages "
        "instead (extra graspbridge[mcap])",
    )
    p.add_argument(
        "--log-every",
        metavar="N",
        type=positive_int("a number of cycles", MAX_LOG_EVERY),
        default=1,
        help="log one cycle in N (default 1: every cycle); a cycle with an event (a clamp, a contact, "
        "a fault, the stop) and the first of each phase are always logged",
    )
    p.add_argument(
        "--force", action="store_true", help="overwrite an existing --log (never one of the run's inputs)"
    )
    p.add_argument(
        "--rate",
        metavar="HZ",
        type=number_in(0, MAX_RATE_HZ, unit="Hz", lo_open=True, what="a rate"),
        default=None,
        help=f"control rate, 0 < HZ <= {MAX_RATE_HZ:g} (default: the source's, 100 Hz for the simulation)",
    )
    p.add_argument(
        "--on-fault",
        choices=("stop", "warn"),
        default="stop",
        help="on an overload/overheating report: stop safely (default) or log and go on",
    )
    p.add_argument(
        "--loads",
        choices=("always", "contact", "never"),
        default="always",
        help="which loads to log and use each cycle: every servo (default), only the contact-sensing "
        "servos while the fingers close, or none (each cycle reads position and load as one block "
        "either way)",
    )
    p.add_argument(
        "--no-setup",
        action="store_true",
        help="do not write the hand file's setup: registers at start (operating mode, limits, gains...)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def load_hand_with_port(args: argparse.Namespace):
    from bridge.handfile import load_hand

    hand = load_hand(args.hand)
    if getattr(args, "port", None) is not None or getattr(args, "baud", None) is not None:
        hand = hand.with_port(args.port, args.baud, getattr(args, "bus", None))
    return hand


def add_nominal(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--nominal",
        action="store_true",
        help="drive servos the hand file gives no calibration with their model's nominal values "
        "(zero at the middle tick, the whole tick range; the joint limits still clamp every goal)",
    )


def check_calibrated(hand, *, nominal: bool, mock: bool) -> None:
    """Servos without a calibration: on mock buses (dry-run) a note on stderr; on a real bus a refusal
    naming each one (exit 2, nothing sent) unless ``--nominal``, then a warning."""
    missing = hand.uncalibrated
    if not missing:
        return
    names = "; ".join(
        f"{s.describe()}: {s.model.name} zero {c.zero}, ticks {c.min}..{c.max}"
        for s, c in ((s, s.calibration) for s in missing)
    )
    if not mock and not nominal:
        raise ConfigError(
            f"{len(missing)} servo(s) have no calibration in the hand file ({names}); run "
            "`graspbridge calibrate` first, or pass --nominal to drive them on their model's nominal values "
            "(the joint limits still clamp every goal)",
            where=hand.path,
        )
    print(
        f"graspbridge: note: {len(missing)} servo(s) have no calibration, so their model's nominal values "
        f"are used (the joint limits still clamp): {names}",
        file=sys.stderr,
    )


def confirm(question: str, yes: bool) -> None:
    """Ask before moving hardware; ``--yes`` skips it. Without a terminal and without --yes: refuse."""
    if yes:
        return
    if not sys.stdin.isatty():
        raise ConfigError("refusing to move hardware without confirmation: pass --yes", where="drive")
    answer = input(f"{question} [y/N] ").strip().lower()
    if answer not in ("y", "yes"):
        raise ConfigError("not confirmed; nothing was sent", where="drive")


RUNS = Path("runs")


def default_log_path(kind: str) -> Path:
    """``runs/<kind>-YYYYmmdd-HHMMSS.csv`` in the current directory. Nothing is created here: the
    folder and the file are made by the log's first row, and a second run in the same second gets
    ``-2`` (``sim.infra.csvlog.CsvLogWriter(unique=True)``)."""
    import time

    return RUNS / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}.csv"


def run_inputs(*paths: str | Path | None) -> list[Path]:
    """The files a run reads (each with its ``.meta.json`` sidecar), which its log must never replace."""
    from sim.infra.csvlog import sidecar_path

    out: list[Path] = []
    for p in paths:
        if p:
            out += [Path(p), sidecar_path(p)]
    return out


def scenario_inputs(args: argparse.Namespace, scenario=None) -> list[Path]:
    """The scenario file and the hand geometry file a simulating command reads."""
    from sim.infra.paths import resolve_config

    out = [resolve_config(args.scenario if args.scenario is not None else "default", "scenarios")]
    if scenario is not None:
        out.append(resolve_config(scenario.hand.geometry, "geometry"))
        if scenario.motion.file not in (None, "-"):
            from sim.motion.source import motion_path

            out.append(motion_path(scenario))
    return out


def open_drive_log(args: argparse.Namespace, kind: str, hand, meta: dict[str, Any], inputs: Iterable[Path]):
    """The drive log of this run, checked now (before anything moves) and created by its first row:
    ``--log`` (refused if it exists, unless ``--force``; never an input of the run; MCAP if it ends in
    ``.mcap``, gzipped CSV if it ends in ``.gz``, else CSV), or a new CSV under ``runs/``; one row in
    ``--log-every`` cycles (``DriveLogWriter.keep``)."""
    from bridge.drivelog import DriveLogWriter
    from sim.infra.paths import check_output_folder

    inputs = [*inputs, *run_inputs(hand.path)]
    every = getattr(args, "log_every", 1)
    if args.log and Path(args.log).suffix.lower() == ".mcap":
        from bridge.formats.mcaplog import mcap_drive_log

        return mcap_drive_log(args.log, hand, meta, force=args.force, inputs=inputs, every=every)
    if args.log and Path(args.log).suffix.lower() == ".gz":
        from bridge.formats.gzlog import GzipCsvLogWriter

        path, force = args.log, args.force

        def gzipped(columns, full_meta):
            return GzipCsvLogWriter(path, columns, full_meta, force=force, inputs=inputs, what="drive log")

        return DriveLogWriter(
            path, hand.ids, meta, measured_joints=hand.mapped_joints, make_writer=gzipped, every=every
        )
    if args.log:
        return DriveLogWriter(
            args.log,
            hand.ids,
            meta,
            measured_joints=hand.mapped_joints,
            force=args.force,
            inputs=inputs,
            lazy=True,
            every=every,
        )
    check_output_folder(RUNS, what="drive log")
    return DriveLogWriter(
        default_log_path(kind),
        hand.ids,
        meta,
        measured_joints=hand.mapped_joints,
        lazy=True,
        unique=True,
        every=every,
    )


def open_trajectory_log(path: str, scenario, *, force: bool, inputs: Iterable[Path]):
    """``simulate --log``: the trajectory log, checked now; MCAP if the path ends in ``.mcap``, else CSV
    (``sim.trajectory.TrajectoryLog``)."""
    if Path(path).suffix.lower() == ".mcap":
        from bridge.formats.mcaplog import McapTrajectoryLog

        return McapTrajectoryLog(path, scenario, force=force, inputs=inputs)
    if Path(path).suffix.lower() == ".gz":
        from bridge.formats.gzlog import GzipTrajectoryLog

        return GzipTrajectoryLog(path, scenario, force=force, inputs=inputs)
    from sim.trajectory import TrajectoryLog

    return TrajectoryLog(path, scenario, force=force, inputs=inputs)


def run_totals(result, log, seconds: float) -> dict[str, Any]:
    """A run's totals for its summary: the wall time, the cycles per second (the start ramp
    included), the peak resident memory, and what the log cost: its size on disk and rows per
    second (``log_bytes`` None when there is no file)."""
    from bridge.progress import peak_rss_mb

    cycles = result.cycles + result.ramp_cycles
    size = None
    if log.created:
        try:
            size = Path(log.path).stat().st_size
        except OSError:
            pass
    peak = peak_rss_mb()
    return {
        "elapsed_s": round(seconds, 3),
        "cycles_per_s": round(cycles / seconds, 1) if seconds > 0 else None,
        "cycle_ms": result.cycle_ms.summary(),
        "max_rss_mb": None if peak is None else round(peak, 1),
        "log_bytes": size,
        "log_rows_per_s": round(log.rows / seconds, 1) if seconds > 0 else None,
    }


def close_log(log, **meta: Any) -> None:
    """Close a drive log on the way out of a run; a sidecar that can no longer be written (the disk
    that just filled up) must not hide the error that stopped the run."""
    from sim.infra.errors import OutputError

    try:
        log.close(**meta)
    except OutputError:
        if sys.exc_info()[0] is None:
            raise


def grasp_meta(source) -> dict[str, Any]:
    """For the sidecar: the grasp a simulated run chose (``sim.grasp``; nothing for a replay), from
    the model the run built."""
    grasps = getattr(getattr(source, "model", None), "grasps", ())
    return grasps[0].as_dict() if grasps else {}


def read_reports(buses: dict) -> dict[str, Any]:
    """For the sidecar: how each bus read its servos (``Bus.read_report``: the ``sync_read`` setting,
    the scheme chosen -- fast, sync, single or mixed -- and what the ``auto`` probe found)."""
    out = {}
    for name, bus in buses.items():
        try:
            out[name] = bus.read_report()
        except Exception as err:  # a sidecar must not hide the error that stopped the run
            out[name] = {"error": str(err)}
    return out


def log_meta(hand, scenario=None, **extra: Any) -> dict[str, Any]:
    meta: dict[str, Any] = {
        "hand": {"path": hand.path, "sha256": hand.sha256, "text": hand.text, "name": hand.name},
        "buses": {
            n: {"protocol": b.protocol, "port": b.port, "baud": b.baud, "sync_read": b.sync_read}
            for n, b in hand.buses.items()
        },
        "servos": [
            {
                "id": s.id,
                "name": s.label,
                "model": s.model.name,
                "bus": s.bus,
                "joints": dict(s.joints),
                "role": s.role,
            }
            | {"calibrated": not s.calibration.nominal}
            | ({"hold": s.hold} if s.role == "hold" else {})
            for s in hand.servos
        ],
        "unmeasured_joints": list(hand.unmapped),
        "units": {
            "t": "s",
            "q.*": "rad (palm_t*: m)",
            "q_meas.*": "rad (palm_t*: m), empty when not read this cycle",
            "goal/pos": "ticks",
            "load": "model load units",
            "cycle_ms/late_ms": "ms",
        },
    }
    if scenario is not None:
        meta["scenario"] = scenario.flat()
    meta.update(extra)
    return meta


def _text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return ", ".join(f"{k}={_text(v)}" for k, v in value.items()) or "-"
    if isinstance(value, (list, tuple)):
        return ", ".join(_text(v) for v in value) or "-"
    return str(value)


def print_summary(summary: dict[str, Any], as_json: bool) -> None:
    """The summary of a run: ``key  value`` lines, or one JSON object with ``--json``."""
    import json

    if as_json:
        json.dump(summary, sys.stdout, indent=2)
        print()
        return
    width = max(len(k) for k in summary)
    for k, v in summary.items():
        print(f"{k:<{width}}  {_text(v)}")
