"""``graspbridge scan``: list the servos that answer on a port."""

from __future__ import annotations

import argparse

NAME = "scan"
HELP = "Ping every ID on a port and list the servos found (ID, model)."


def _ids(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def configure(p: argparse.ArgumentParser) -> None:
    from bridge.buses.registry import PROTOCOL_CHOICES

    p.add_argument("--port", required=True, metavar="PORT", help="serial port (device, pty path or URL)")
    p.add_argument("--protocol", required=True, choices=[c for c in PROTOCOL_CHOICES if c != "mock"])
    p.add_argument("--baud", type=int, default=1_000_000, metavar="B", help="baud rate (default 1000000)")
    p.add_argument(
        "--ids",
        type=_ids,
        default=None,
        metavar="A-B,C",
        help="IDs to try (default: every ID the protocol allows)",
    )
    p.add_argument("--json", action="store_true", help="print the servos found as JSON")


def run(args: argparse.Namespace) -> int:
    import json
    import sys

    from bridge.buses.registry import create_bus
    from bridge.progress import Progress

    with create_bus(args.protocol, args.port, args.baud, {}) as bus:
        ids = list(args.ids if args.ids is not None else bus.id_range)
        progress = Progress("scan")
        found = []
        for k, sid in enumerate(ids, 1):
            found.extend(bus.scan([sid]))
            progress.update(k, len(ids), "ping", 0.035)
        progress.done()
    if args.json:
        json.dump([{"id": i, "model_number": n, "model": m} for i, n, m in found], sys.stdout, indent=2)
        print()
        return 0
    if not found:
        print(f"no servos answered on {args.port} ({args.protocol}, {args.baud} baud)")
        return 1
    print(f"{'id':>3}  {'model':<12} model number")
    for sid, number, name in found:
        print(f"{sid:>3}  {name or 'unknown':<12} {number}")
    return 0
