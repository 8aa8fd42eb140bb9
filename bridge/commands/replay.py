"""``graspbridge replay``: play a log's joint targets on a hand (its real bus, or mock buses)."""

from __future__ import annotations

import argparse

from . import _shared

NAME = "replay"
HELP = "Play the joint targets of a drive log or a simulation trajectory on a hand."


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("logfile", metavar="LOG", help="a drive log or a `simulate --log` trajectory (CSV)")
    _shared.add_hand(p, required=True)
    _shared.add_port(p)
    p.add_argument("--mock", action="store_true", help="replay on mock buses instead of the hand's")
    p.add_argument("--speed", metavar="X", type=float, default=1.0, help="playback speed factor (default 1)")
    _shared.add_drive_options(p)
    p.add_argument("--yes", action="store_true", help="do not ask for confirmation before moving")


def run(args: argparse.Namespace) -> int:
    from bridge.drivelog import read_targets
    from bridge.sources import ReplaySource
    from sim.infra.errors import ConfigError

    if args.mock and args.port:
        raise ConfigError("use either --port or --mock, not both", where="replay")
    if not args.speed > 0:
        raise ConfigError(f"must be > 0, got {args.speed}", key="--speed", where="replay")
    hand = _shared.load_hand_with_port(args)
    if args.mock:
        hand = hand.with_mock_buses()
        args.yes = True
    targets = read_targets(args.logfile, needed_joints=hand.mapped_joints)
    for w in targets.warnings:
        print(f"graspbridge: warning: {w}")
    dt = 1.0 / args.rate if args.rate else _log_dt(targets)
    source = ReplaySource(targets, dt, args.speed)
    from .drive import drive_source

    return drive_source(args, hand, source, kind="replay")


def _log_dt(targets) -> float:
    """The log's own period (median row spacing), or 100 Hz."""
    import numpy as np

    d = np.diff(targets.t)
    d = d[d > 0]
    return float(np.median(d)) if d.size else 0.01
