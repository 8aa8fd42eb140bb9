"""``graspbridge scan``: list the servos that answer on a port."""

from __future__ import annotations

import argparse

from ._shared import BAUD

NAME = "scan"
HELP = "Ping every ID on a port and list the servos found (ID, model)."


MAX_ID = 253  # the largest servo ID any protocol has (Protocol 1.0, Feetech); 254 is broadcast


def _ids(text: str) -> list[int]:
    """``1-30,40`` -> the IDs, each in 0..253 (each protocol's own range is checked before the scan)."""
    out: list[int] = []
    for part in text.split(","):
        a, sep, b = part.strip().partition("-")
        try:
            lo, hi = int(a), int(b if sep else a)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{part.strip()!r} is not an ID or a range like 1-30") from None
        if lo > hi:
            raise argparse.ArgumentTypeError(f"range {part.strip()!r} goes backwards")
        if lo < 0 or hi > MAX_ID:
            raise argparse.ArgumentTypeError(f"IDs must be in 0..{MAX_ID}, got {part.strip()!r}")
        out.extend(range(lo, hi + 1))
    return list(dict.fromkeys(out))


def _baud_or_all(text: str) -> int | str:
    return "all" if text.strip().lower() == "all" else BAUD(text)


def configure(p: argparse.ArgumentParser) -> None:
    from bridge.buses.registry import PROTOCOL_CHOICES

    p.add_argument("--port", required=True, metavar="PORT", help="serial port (device, pty path or URL)")
    p.add_argument("--protocol", required=True, choices=[c for c in PROTOCOL_CHOICES if c != "mock"])
    p.add_argument(
        "--baud",
        type=_baud_or_all,
        default=1_000_000,
        metavar="B|all",
        help="baud rate (default 1000000), or 'all': every baud the protocol allows, one after another",
    )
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
    from bridge.handfile import BAUD_RATES
    from bridge.ports import Found, scan_bauds
    from bridge.progress import Progress
    from sim.infra.errors import ConfigError

    bauds = list(BAUD_RATES[args.protocol]) if args.baud == "all" else [args.baud]
    bus = create_bus(args.protocol, args.port, bauds[0], {})
    ids = list(args.ids if args.ids is not None else bus.id_range)
    outside = [i for i in ids if i not in bus.id_range]
    if outside:
        r = bus.id_range
        raise ConfigError(
            f"{args.protocol} servo IDs are {r.start}..{r.stop - 1}; {outside[0]} is outside", where="--ids"
        )
    progress = Progress("scan")
    found: list[Found] = []
    total = len(bauds) * len(ids)
    for k, baud in enumerate(bauds):
        if args.ids is None and bus.has_broadcast_ping:  # every ID: one broadcast PING per baud
            found.extend(scan_bauds(args.protocol, args.port, [baud], None))
            progress.update((k + 1) * len(ids), total, f"broadcast ping at {baud}", 0.8 / max(1, len(ids)))
            continue
        with create_bus(args.protocol, args.port, baud, {}) as bus:
            for j, sid in enumerate(ids, 1):
                found.extend(Found(baud, i, n, m) for i, n, m in bus.scan([sid]))
                progress.update(
                    k * len(ids) + j, total, f"ping at {baud}" if len(bauds) > 1 else "ping", 0.035
                )
    progress.done()
    if args.json:
        rows = [{"baud": f.baud, "id": f.id, "model_number": f.model_number, "model": f.model} for f in found]
        json.dump(rows, sys.stdout, indent=2)
        print()
        return 0
    if not found:
        print(f"no servos answered on {args.port} ({args.protocol}, {', '.join(map(str, bauds))} baud)")
        return 1
    print(f"{'baud':>8}  {'id':>3}  {'model':<12} model number")
    for f in found:
        print(f"{f.baud:>8}  {f.id:>3}  {f.model or 'unknown':<12} {f.model_number}")
    return 0
