"""Session set-up shared by every test."""

from __future__ import annotations


def pytest_sessionstart(session) -> None:
    """Compile (or load) the simulation kernel once, in this process, before any test runs.

    On a fresh clone numba compiles it (about 10 s) and caches it beside the source; without this,
    the first test to simulate would pay that inside its own timeouts, possibly in a subprocess (a
    drive killed by a signal, say) that several tests start at once.
    """
    from sim import kernel

    if kernel.available():
        from sim.model import build_model
        from sim.scenario import load_scenario
        from sim.state import initial_state

        model = build_model(load_scenario("default"))
        kernel.step(model, initial_state(model))
