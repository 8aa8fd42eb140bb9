"""``graspbridge ports``: list the serial ports with their USB descriptions, or find the adapter's."""

from __future__ import annotations

import argparse

NAME = "ports"
HELP = "List serial ports with their USB descriptions; --find: the one you unplug."


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--find",
        action="store_true",
        help="find the servo adapter's port: you unplug it when asked, and the port that went away is it",
    )
    p.add_argument("--json", action="store_true", help="print the ports as JSON")


def run(args: argparse.Namespace) -> int:
    import dataclasses
    import json
    import sys

    from bridge import ports

    if args.find:

        def ask(prompt: str) -> None:
            print(prompt, flush=True)
            if not sys.stdin.readline():
                from sim.infra.errors import ConfigError

                raise ConfigError("the input ended before the adapter was unplugged", where="ports --find")

        found = ports.find_port(ports.list_ports, ask, print)
        if args.json:
            print(json.dumps(dataclasses.asdict(found)))
        return 0
    listed = ports.list_ports()
    if args.json:
        print(json.dumps([dataclasses.asdict(p) for p in listed], indent=2))
        return 0
    if not listed:
        print("no serial ports found")
        return 1
    for p in listed:
        print(p.line())
    return 0
