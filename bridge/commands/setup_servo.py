"""``graspbridge setup-servo``: give the one servo on a bus its ID, baud and Return Delay Time."""

from __future__ import annotations

import argparse

from ._shared import BAUD

NAME = "setup-servo"
HELP = "Give the one servo on a port a new ID (and baud, Return Delay Time); refuses if several answer."


def configure(p: argparse.ArgumentParser) -> None:
    from bridge.buses.registry import PROTOCOL_CHOICES

    from .scan import _ids

    p.add_argument("--port", required=True, metavar="PORT", help="serial port (device, pty path or URL)")
    p.add_argument("--protocol", required=True, choices=[c for c in PROTOCOL_CHOICES if c != "mock"])
    p.add_argument("--id", required=True, type=int, metavar="NEW", help="the ID to give the servo")
    p.add_argument(
        "--baud", type=BAUD, default=None, metavar="B", help="the baud to leave it at (default: its own)"
    )
    p.add_argument(
        "--return-delay",
        type=int,
        default=None,
        metavar="N",
        help="Return Delay Time register value (2 µs units; 0 for the fastest bus)",
    )
    p.add_argument(
        "--search-baud",
        type=BAUD,
        default=None,
        metavar="B",
        help="look for the servo at this baud only (default: every baud the protocol allows)",
    )
    p.add_argument("--ids", type=_ids, default=None, metavar="A-B,C", help="IDs to look at (default: all)")


def run(args: argparse.Namespace) -> int:
    from bridge.handfile import BAUD_RATES
    from bridge.servo_id import setup_servo
    from sim.infra.errors import ConfigError

    if args.return_delay is not None and not 0 <= args.return_delay <= 254:
        raise ConfigError(f"must be 0..254 (2 µs units), got {args.return_delay}", where="--return-delay")
    bauds = [args.search_baud] if args.search_baud else list(BAUD_RATES[args.protocol])
    result = setup_servo(
        args.protocol,
        args.port,
        args.id,
        search_bauds=bauds,
        baud=args.baud,
        return_delay=args.return_delay,
        ids=args.ids,
    )
    if result is None:
        print(f"no servo answered on {args.port} ({args.protocol}) at {', '.join(map(str, bauds))} baud")
        return 1
    f = result.found
    what = "; ".join(result.written) or "nothing to change"
    print(
        f"servo {f.id} ({f.model or f.model_number}) at {f.baud} baud is now ID {result.id} "
        f"at {result.baud} baud ({what}); checked by a ping and read-back"
    )
    return 0
