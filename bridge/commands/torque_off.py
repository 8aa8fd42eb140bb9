"""``graspbridge torque-off``: turn torque off on every servo of a hand."""

from __future__ import annotations

import argparse
import sys

from . import _shared

NAME = "torque-off"
HELP = "Turn torque off on every servo of a hand (each bus), and say which did not acknowledge."


def configure(p: argparse.ArgumentParser) -> None:
    _shared.add_hand(p, required=True)
    _shared.add_port(p)


def run(args: argparse.Namespace) -> int:
    from bridge.drive import bus_for

    hand = _shared.load_hand_with_port(args)
    failures = []
    for name in hand.buses:
        with bus_for(hand, name) as bus:
            failures.extend(bus.torque_off_all())
    for err in failures:
        sid = getattr(err, "servo_id", None)
        joint = ("+".join(hand.servo(sid).joints) or "(hold)") if sid in hand.ids else "?"
        print(f"graspbridge: error: {err} [joint {joint}]", file=sys.stderr)
    n = len(hand.servos) - len(failures)
    print(f"torque off on {n}/{len(hand.servos)} servos")
    return 3 if failures else 0
