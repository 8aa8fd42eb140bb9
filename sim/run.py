"""Running scenarios: ``simulate(scenarios)`` steps a batch to the end and evaluates it.

All scenarios of the batch advance together; one whose ``duration`` is shorter than the others' is
frozen after its last step (its state stops changing, ``t`` included). ``on_step(model, state)`` is
called after every step with the whole batch's new state (not for the initial state, which is
``RunResult.initial``); a trajectory logger hooks in there. With ``record=True`` the stacked trajectory
(initial state first) is kept in memory.

Memory: ``simulate`` does not touch the process's allocator; a caller running big batches may call
``sim.infra.memory.keep_freed_memory()`` first (the benchmark and ``graspbridge sweep`` do).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np

from .backend import step_function
from .metrics import Metrics, MetricsAccumulator
from .model import Model, build_model
from .scenario import Scenario
from .state import State, initial_state


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Stacked states, initial state first: S = steps + 1 rows (the longest scenario's steps)."""

    t: np.ndarray  # (S, B) s
    phase: np.ndarray  # (S, B) int8 index into names.PHASES
    q: np.ndarray  # (S, B, 25) names.JOINTS order
    pos: np.ndarray  # (S, B, 16, 3) m, names.PARTICLES order
    contact: np.ndarray  # (S, B, 16) bool, State.collided


@dataclass(frozen=True, eq=False)
class RunResult:
    model: Model
    initial: State
    final: State
    metrics: list[Metrics]  # one per scenario, batch order
    trajectory: Trajectory | None  # only with record=True


def freeze(old: State, new: State, active: np.ndarray) -> State:
    """``new`` where ``active`` (B,), else ``old``: scenarios that have run their duration stop."""
    values = {}
    for f in fields(State):
        a, b = getattr(old, f.name), getattr(new, f.name)
        mask = active.reshape((-1,) + (1,) * (np.ndim(b) - 1))
        values[f.name] = np.where(mask, b, a)
    return State(**values)


def simulate(
    scenarios: Scenario | Sequence[Scenario],
    *,
    on_step: Callable[[Model, State], None] | None = None,
    record: bool = False,
    backend: str | None = None,
) -> RunResult:
    """Build the batch, run every scenario for its duration, return the final state and metrics.

    ``backend``: ``auto``, ``compiled`` or ``numpy`` (see ``sim.backend``; default: the
    ``GRASPBRIDGE_SIM_BACKEND`` environment variable, else auto)."""
    step = step_function(backend)
    model = build_model(scenarios)
    state = initial = initial_state(model)
    acc = MetricsAccumulator(model, state)
    total = int(model.steps.max())
    uniform = bool((model.steps == total).all())
    rows: list[State] = [state] if record else []
    for i in range(total):
        new = step(model, state)
        if not uniform:
            new = freeze(state, new, i < model.steps)
        state = new
        acc.update(model, state)
        if on_step is not None:
            on_step(model, state)
        if record:
            rows.append(state)
    trajectory = None
    if record:
        trajectory = Trajectory(
            t=np.stack([s.t for s in rows]),
            phase=np.stack([s.phase for s in rows]),
            q=np.stack([s.q for s in rows]),
            pos=np.stack([s.pos for s in rows]),
            contact=np.stack([s.collided for s in rows]),
        )
    return RunResult(model, initial, state, acc.finish(model, state), trajectory)
