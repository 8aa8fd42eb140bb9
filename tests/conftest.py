"""Session set-up shared by every test."""

from __future__ import annotations

import signal
import sys

import pytest

# Tests that drive the emulator over a pseudo-terminal and time its replies. The emulator answers from
# a thread of the test process; a client that polls the port holding the GIL (the vendor SDKs' receive
# loops do; graspbridge's buses wait in select instead) left that thread to CPython's forced switches,
# 5 ms apart, once per blocking call it made, so a reply could miss its deadline: an SDK timeout, an
# unanswered ping, a reply counted a cycle late. pytest_configure shortens the switch interval, which
# bounds that wait at 0.5 ms; these tests are still re-run at most twice, and one that fails three
# times running fails the suite (README, "Emulator timing in the tests").
PTY_TIMED = (
    "tests/emulator/",
    "tests/integration/",
    "tests/bridge/test_bus_contract.py",
    "tests/bridge/test_bus_emulated.py",
    "tests/bridge/test_bus_sdk.py",
    "tests/bridge/test_cli_drive.py",
    "tests/bridge/test_cli_outputs_options.py",
    "tests/bridge/test_safety_mutants.py",
)


SWITCH_INTERVAL_S = 0.0005


# Signals a shell ignores for the commands it starts: SIGINT and SIGQUIT for a job put in the
# background by a shell without job control (``pytest &`` in a script), SIGHUP under ``nohup``. An
# ignored disposition is inherited by every child, and the torque guard rightly leaves an ignored
# signal alone, so the tests that signal a child ``graspbridge`` (Ctrl-C at a calibration prompt, a
# SIGINT mid-dry-run) would see it ignored and the run go on. The tests expect a foreground shell's.
SHELL_IGNORED = tuple(getattr(signal, n) for n in ("SIGINT", "SIGQUIT", "SIGHUP") if hasattr(signal, n))


def _foreground_signals() -> None:
    for sig in SHELL_IGNORED:
        if signal.getsignal(sig) == signal.SIG_IGN:
            signal.signal(sig, signal.default_int_handler if sig == signal.SIGINT else signal.SIG_DFL)


def pytest_configure(config) -> None:
    sys.setswitchinterval(SWITCH_INTERVAL_S)
    _foreground_signals()


@pytest.fixture(autouse=True)
def _empty_block_caches():
    """Every test starts with the present and health blocks uncomputed, so a test that reads through
    them runs the code that works them out. Mutation testing forks each mutant from a process whose
    earlier test run filled these module caches: a mutant of that code would otherwise never run."""
    from bridge.buses import health, present

    present._BLOCKS.clear()
    health._BLOCKS.clear()


def pytest_collection_modifyitems(config, items) -> None:
    for item in items:
        if item.nodeid.startswith(PTY_TIMED):
            item.add_marker(pytest.mark.flaky(reruns=2))


def pytest_sessionstart(session) -> None:
    """Compile (or load) the simulation once, in this process, before any test runs.

    On a fresh clone numba compiles it (about 15 s) and caches it beside the source; without this,
    the first test to simulate would pay that inside its own timeouts, possibly in a subprocess (a
    drive killed by a signal, say) that several tests start at once.
    """
    from sim.run import compile_simulation

    compile_simulation()
