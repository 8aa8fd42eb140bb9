"""``graspbridge calibrate``: record each servo's range by hand and write it into the hand file.

A thin layer over ``bridge.calibrate_session`` (whose docstring shows the interaction): it reads key
presses from stdin (a terminal or a pipe), prints to stdout, and turns an abort into its exit code
(130 for Ctrl-C, 143 for SIGTERM, 2 when stdin ends first).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import _shared

NAME = "calibrate"
HELP = "Record each servo's range by hand (torque off) and write the calibration into the hand file."
MAX_MARGIN_DEG = 20.0  # more eats most of a finger joint's travel (1000 made min = max on every servo)


def configure(p: argparse.ArgumentParser) -> None:
    _shared.add_hand(p, required=True)
    _shared.add_port(p)
    p.add_argument("--yes", action="store_true", help="write the result without asking after the summary")
    p.add_argument(
        "--output",
        metavar="FILE",
        default=None,
        help="write the calibrated hand file here (default: the hand file itself; required for a "
        "shipped hand given by name)",
    )
    p.add_argument(
        "--each",
        choices=("finger", "servo"),
        default="finger",
        help="one step per finger (default) or per servo",
    )
    p.add_argument(
        "--keep-zero",
        action="store_true",
        help="keep the file's zero ticks (skip the zero-pose step; only min/max are recorded)",
    )
    p.add_argument(
        "--margin",
        metavar="DEG",
        type=_shared.number_in(0, MAX_MARGIN_DEG, unit="degrees", what="a margin"),
        default=1.0,
        help=f"degrees kept clear of each end of the recorded travel, 0 <= DEG <= {MAX_MARGIN_DEG:g} "
        "(default 1)",
    )


def _read_line() -> str:
    line = sys.stdin.readline()
    if not line:
        raise EOFError
    return line.rstrip("\n")


def _write(text: str) -> None:
    print(text, flush=True)


def run(args: argparse.Namespace) -> int:
    from bridge.calibrate_session import CalibrationAbortedError, CalibrationSession
    from bridge.calibrate_view import LiveView
    from bridge.drive import bus_for
    from sim.infra.errors import ConfigError

    hand = _shared.load_hand_with_port(args)
    output = args.output
    if output is None:
        if not Path(args.hand).is_file():
            raise ConfigError(
                f"{args.hand} is a shipped example: copy it (cp {hand.path} my-hand.yaml) and calibrate "
                "the copy, or pass --output FILE",
                where="calibrate",
            )
        output = hand.path
    from sim.infra.paths import check_output

    # The output is checked now, not at the end of the session. It may be the hand file itself (the
    # point of calibrating in place) or an existing file (the summary asks before writing).
    check_output(output, what="calibrated hand file", force=True)
    buses = {name: bus_for(hand, name) for name in hand.buses}
    session = CalibrationSession(
        hand,
        buses,
        read_line=_read_line,
        write=_write,
        each=args.each,
        zero_pose=not args.keep_zero,
        margin=args.margin,
        output=output,
        yes=args.yes,
        live=LiveView(sys.stdout),  # in place on a terminal, plain lines now and then elsewhere
    )
    try:
        session.run()
    except CalibrationAbortedError as err:
        print(f"graspbridge: {err}", file=sys.stderr)
        return err.exit_code
    return 0
