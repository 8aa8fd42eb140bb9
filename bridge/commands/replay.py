"""``graspbridge replay``: play a log's joint targets on a hand (its real bus, or mock buses)."""

from __future__ import annotations

import argparse
import sys

from . import _rerun, _shared

NAME = "replay"
HELP = "Play the joint targets of a drive log or a simulation trajectory on a hand."
MAX_SPEED = 1000.0


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "logfile",
        metavar="LOG",
        help="a drive log or a `simulate --log` trajectory (CSV or .mcap), or JointState messages in an "
        "MCAP file or a ROS 2 bag folder (extra graspbridge[mcap])",
    )
    _shared.add_hand(p, required=True)
    _shared.add_port(p)
    p.add_argument("--mock", action="store_true", help="replay on mock buses instead of the hand's")
    p.add_argument(
        "--realtime",
        action="store_true",
        help="with --mock: pace the loop in real time (default: virtual time, as fast as it runs)",
    )
    p.add_argument(
        "--speed",
        metavar="X",
        type=_shared.number_in(0, MAX_SPEED, lo_open=True, what="a speed factor"),
        default=1.0,
        help=f"playback speed factor, 0 < X <= {MAX_SPEED:g} (default 1)",
    )
    _shared.add_drive_options(p)
    _shared.add_nominal(p)
    _rerun.add_rerun(p)
    p.add_argument("--yes", action="store_true", help="do not ask for confirmation before moving")


def run(args: argparse.Namespace) -> int:
    from bridge.drivelog import read_targets
    from bridge.sources import ReplaySource
    from sim.infra.errors import ConfigError

    if args.mock and args.port:
        raise ConfigError("use either --port or --mock, not both", where="replay")
    if args.realtime and not args.mock:
        raise ConfigError("--realtime is for --mock (a real bus always runs in real time)", where="replay")
    hand = _shared.load_hand_with_port(args)
    clock = sleep = None
    if args.mock:
        hand = hand.with_mock_buses()
        args.yes = True
        if not args.realtime:
            from bridge.buses.mock import ManualClock

            clock = ManualClock()
            sleep = clock.advance
    targets = read_targets(args.logfile, needed_joints=hand.mapped_joints)
    for w in targets.warnings:
        print(f"graspbridge: warning: {w}", file=sys.stderr)
    dt = 1.0 / args.rate if args.rate else _log_dt(targets)
    source = ReplaySource(targets, dt, args.speed)
    from .drive import drive_source

    inputs = _shared.run_inputs(args.logfile)
    return drive_source(args, hand, source, kind="replay", inputs=inputs, clock=clock, sleep=sleep)


def _log_dt(targets) -> float:
    """The log's own period (median row spacing), or 100 Hz."""
    import numpy as np

    d = np.diff(targets.t)
    d = d[d > 0]
    return float(np.median(d)) if d.size else 0.01
