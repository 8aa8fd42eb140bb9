"""Session set-up shared by every test."""

from __future__ import annotations


def pytest_sessionstart(session) -> None:
    """Compile (or load) the simulation once, in this process, before any test runs.

    On a fresh clone numba compiles it (about 20 s) and caches it beside the source; without this,
    the first test to simulate would pay that inside its own timeouts, possibly in a subprocess (a
    drive killed by a signal, say) that several tests start at once.
    """
    from sim.run import compile_simulation

    compile_simulation()
