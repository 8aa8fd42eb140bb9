"""Which implementation of the step runs: the compiled kernel or the numpy reference.

``GRASPBRIDGE_SIM_BACKEND`` (or the ``backend`` argument of :func:`sim.run.simulate`) names it:

- ``auto`` (the default): ``compiled`` when numba can be imported, else ``numpy``;
- ``compiled``: :func:`sim.kernel.step`, the per-scenario step compiled by numba (fast at any batch
  size; the first run on a machine compiles it, about 10 s, then it is cached);
- ``numpy``: :func:`sim.step.step_numpy`, the vectorised reference.

Both compute the same physics; ``tests/sim/test_sim_kernel.py`` checks that they agree.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from .infra.errors import ConfigError

ENV = "GRASPBRIDGE_SIM_BACKEND"
NAMES: tuple[str, ...] = ("auto", "compiled", "numpy")


def resolve(name: str | None = None) -> str:
    """``compiled`` or ``numpy``: the backend ``name`` (default: the environment variable, else auto)
    stands for. Raises ConfigError for an unknown name, or ``compiled`` without numba."""
    from . import kernel

    chosen = name if name is not None else os.environ.get(ENV, "auto") or "auto"
    if chosen not in NAMES:
        raise ConfigError(
            f"unknown simulation backend {chosen!r}; expected one of {', '.join(NAMES)}", key=ENV
        )
    if chosen == "auto":
        return "compiled" if kernel.available() else "numpy"
    if chosen == "compiled" and not kernel.available():
        raise ConfigError(
            "the compiled backend needs numba, which cannot be imported here "
            "(pip install numba, or set it to numpy or auto)",
            key=ENV,
        )
    return chosen


def step_function(name: str | None = None) -> Callable:
    """The ``step(model, state) -> State`` of the backend :func:`resolve` picks."""
    if resolve(name) == "compiled":
        from .kernel import step

        return step
    from .step import step_numpy

    return step_numpy
