"""The ``graspbridge`` command line: a thin layer over library functions.

``main(argv=None) -> int`` so tests can call it. Expected failures print one line
``graspbridge: error: ...`` (no traceback); bugs keep their traceback. Exit codes:

- 0: done; 1: nothing found (``scan``, ``ports``, ``setup-servo``);
- 2: bad input — a file, an option, a log, a port that is missing or busy, a target refused as unsafe,
  an output path that cannot be used (all checked before anything moves);
- 3: a run failed part-way — a servo stopped answering or reported a fault (the message names the
  servo ID and its joint; torque is off), the port went away (the message names the port and the
  servos on which torque could not be confirmed off), or the log could not be written (torque off);
- 128 + N: stopped by signal N, one of ``bridge.guard.STOP_SIGNALS`` (129 SIGHUP, 130 Ctrl-C,
  143 SIGTERM ...), torque off.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence
from types import ModuleType

from sim import __version__
from sim.infra.errors import ConfigError

from . import commands
from .errors import BridgeError, PortError, SafetyError

EXIT_USAGE = 2
EXIT_HARDWARE = 3


def _command_modules() -> list[ModuleType]:
    mods = []
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        mods.append(importlib.import_module(f"{commands.__name__}.{info.name}"))
    return mods


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="graspbridge",
        description="Simulate a hand grasping an object and drive a servo hand from it.",
    )
    parser.add_argument("--version", action="version", version=f"graspbridge {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.configure(p)
        p.set_defaults(_run=mod.run)
    return parser


def error_line(err: BaseException) -> str:
    """The one line a user sees for an expected failure (several problems stay one per line)."""
    return "\n".join(f"graspbridge: error: {line}" for line in str(err).splitlines() or [""])


def _say(line: str) -> None:
    """A last line on stderr; a terminal that has gone (the SIGHUP of a closed window) is no error."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except (ConfigError, PortError, SafetyError) as err:
        _say(error_line(err))
        return EXIT_USAGE
    except BridgeError as err:
        _say(error_line(err))
        return EXIT_HARDWARE
    except KeyboardInterrupt as err:  # Ctrl-C, or any STOP_SIGNALS through bridge.guard.StopRequested
        from .guard import signal_name

        signum = getattr(err, "signum", 2)
        _say(f"graspbridge: stopped by signal {signum} ({signal_name(signum)})")
        return 128 + signum
    except BrokenPipeError:  # e.g. `graspbridge simulate --json | head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
