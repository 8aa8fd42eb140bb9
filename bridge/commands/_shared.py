"""Arguments and steps the hardware commands share (not a subcommand: the name starts with _)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sim.infra.errors import ConfigError


def prepare_simulation() -> None:
    """Before a command simulates: when this is the first run on the machine (numba's cache has no
    compiled simulation yet), say on stderr that it is being compiled, and how long that took."""
    from sim.run import compile_simulation, needs_compile

    if needs_compile():
        print(
            "graspbridge: compiling the simulation (first run on this machine, about 15 s; cached after)",
            file=sys.stderr,
            flush=True,
        )
        seconds = compile_simulation()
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


def add_port(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--port",
        metavar="PORT",
        default=None,
        help="serial port for the hand's bus (a device, a pty path, or a pyserial URL)",
    )
    p.add_argument("--baud", metavar="B", type=int, default=None, help="baud rate (default: the hand file's)")
    p.add_argument(
        "--bus",
        metavar="NAME",
        default=None,
        help="which of the hand's buses --port/--baud replace (needed if it has several)",
    )


def add_drive_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--log", metavar="FILE.csv", default=None, help="drive log, one row per cycle, plus FILE.meta.json"
    )
    p.add_argument(
        "--rate",
        metavar="HZ",
        type=float,
        default=None,
        help="control rate (default: the source's, 100 Hz for the simulation)",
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
        help="which loads to read each cycle: every servo (default), only the contact-sensing servos "
        "while the fingers close (saves a sync read per cycle), or none",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def load_hand_with_port(args: argparse.Namespace):
    from bridge.handfile import load_hand

    hand = load_hand(args.hand)
    if getattr(args, "port", None) is not None or getattr(args, "baud", None) is not None:
        hand = hand.with_port(args.port, args.baud, getattr(args, "bus", None))
    return hand


def confirm(question: str, yes: bool) -> None:
    """Ask before moving hardware; ``--yes`` skips it. Without a terminal and without --yes: refuse."""
    if yes:
        return
    if not sys.stdin.isatty():
        raise ConfigError("refusing to move hardware without confirmation: pass --yes", where="drive")
    answer = input(f"{question} [y/N] ").strip().lower()
    if answer not in ("y", "yes"):
        raise ConfigError("not confirmed; nothing was sent", where="drive")


def default_log_path(kind: str) -> Path:
    """``runs/<kind>-YYYYmmdd-HHMMSS.csv`` in the current directory (created if needed)."""
    import time

    runs = Path("runs")
    runs.mkdir(exist_ok=True)
    return runs / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}.csv"


def log_meta(hand, scenario=None, **extra: Any) -> dict[str, Any]:
    meta: dict[str, Any] = {
        "hand": {"path": hand.path, "sha256": hand.sha256, "text": hand.text, "name": hand.name},
        "buses": {n: {"protocol": b.protocol, "port": b.port, "baud": b.baud} for n, b in hand.buses.items()},
        "servos": [
            {"id": s.id, "model": s.model.name, "bus": s.bus, "joints": dict(s.joints)} for s in hand.servos
        ],
        "units": {
            "t": "s",
            "q.*": "rad (palm_t*: m)",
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
