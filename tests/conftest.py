"""Session set-up shared by every test."""

from __future__ import annotations

import pytest

# Tests that drive the emulator over a pseudo-terminal and time its replies. The emulator answers from
# a thread, and now and then (more often on a loaded machine) it misses a reply deadline: an SDK
# timeout, an unanswered ping, a reply counted a cycle late. Such a test is re-run at most twice; one
# that fails three times running fails the suite. The cause is open (README, "Known flake").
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
