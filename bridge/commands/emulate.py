"""``graspbridge emulate``: a hand's servos on a pseudo-terminal, until SIGINT or SIGTERM.

The first line of stdout is the device path of the (first) bus, flushed at once, so a script can do
``port=$(graspbridge emulate --hand sim25 | head -1)``; a hand with several buses prints one path per
line, in the file's order. What each bus is goes to stderr.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

NAME = "emulate"
HELP = "Answer as a hand's servos on a pseudo-terminal (prints its path first); stop with Ctrl-C."


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("--hand", metavar="FILE", help="hand file or shipped name (one emulated bus per bus)")
    p.add_argument(
        "--protocol",
        choices=("dynamixel1", "dynamixel2", "feetech-sts", "feetech-scs"),
        help="without --hand: the bus protocol",
    )
    p.add_argument(
        "--ids", metavar="IDS", default="1", help="without --hand: servo IDs, e.g. 1-19 or 1,3,5-7"
    )
    p.add_argument("--model", metavar="MODEL", help="without --hand: the servo model (default: per protocol)")
    p.add_argument(
        "--faults", metavar="SPEC", default=None, help="inject faults, e.g. drop=0.01,seed=1,dead=3@500"
    )
    p.add_argument(
        "--wire-timing",
        action="store_true",
        help="delay bytes by their time on the wire at the client's baud, and replies by the return delay",
    )
    p.add_argument(
        "--baud",
        type=_baud,
        default=None,
        help="initial pty speed, a rate the servos' firmware supports (default: the bus's, else 1000000)",
    )


def _baud(text: str) -> int:
    """A baud rate some servo's firmware supports (the union of the protocols' lists)."""
    from bridge.handfile import BAUD_RATES

    allowed = sorted({b for rates in BAUD_RATES.values() for b in rates})
    try:
        value = int(text)
    except ValueError:
        value = None
    if value not in allowed:
        raise argparse.ArgumentTypeError(
            f"must be one of {', '.join(map(str, allowed))} (the servos' baud rates), got {text}"
        )
    return value


def _emulators(args: argparse.Namespace) -> list[tuple[str, object]]:
    from bridge.emulator import EmulatedServoSpec, Emulator, EmulatorConfigError, parse_faults, parse_ids
    from bridge.emulator.models import DEFAULT_MODEL

    faults = parse_faults(args.faults)
    common = {"faults": faults, "wire_timing": args.wire_timing}
    if args.baud is not None:
        common["baud"] = args.baud
    if args.hand:
        if args.protocol or args.model:
            raise EmulatorConfigError(
                "give either --hand or --protocol/--ids/--model, not both", where="--hand"
            )
        from bridge.handfile import load_hand

        hand = load_hand(args.hand)
        return [(bus, Emulator.from_hand(hand, bus, **common)) for bus in hand.buses]
    if not args.protocol:
        raise EmulatorConfigError("give --hand FILE, or --protocol P with --ids and --model", where="emulate")
    try:
        ids = parse_ids(args.ids)
    except ValueError as err:
        raise EmulatorConfigError(str(err), where="--ids") from None
    model = args.model or DEFAULT_MODEL[args.protocol]
    specs = [EmulatedServoSpec(i, model) for i in ids]
    return [(args.protocol, Emulator(specs, args.protocol, **common))]


def run(args: argparse.Namespace) -> int:
    emulators = _emulators(args)
    stop = threading.Event()

    def _handler(signum, frame):
        stop.set()

    previous = {sig: signal.signal(sig, _handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        for bus, emu in emulators:
            path = emu.start()
            print(path, flush=True)
            ids = ",".join(str(i) for i in emu.ids)
            extra = " with wire timing" if emu.wire_timing else ""
            faults = f", faults {emu.faults}" if not emu.faults.empty else ""
            print(
                f"emulating bus {bus!r}: {emu.protocol}, servos {ids} on {path}{extra}{faults}",
                file=sys.stderr,
            )
        while not stop.wait(0.2):
            if not any(emu.running for _, emu in emulators):  # every port vanished (a fault)
                print("graspbridge: every emulated port has gone away (vanish fault)", file=sys.stderr)
                break
    finally:
        for _, emu in emulators:
            emu.stop()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0
