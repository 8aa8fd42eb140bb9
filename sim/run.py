"""Running scenarios: ``simulate(scenarios)`` steps a batch to the end and evaluates it.

All scenarios of the batch advance together; one whose ``duration`` is shorter than the others' is
frozen after its last step (its state stops changing, ``t`` included). ``on_step(model, state)`` is
called after every step with the whole batch's new state (not for the initial state, which is
``RunResult.initial``); a trajectory logger hooks in there. With ``record=True`` the stacked trajectory
(initial state first) is kept in memory.

Memory: a step allocates its new state's arrays (hundreds of KiB each for large batches). glibc's
malloc hands blocks above 128 KiB back to the kernel on free (mmap, heap trimming), so every step
would page-fault fresh memory — half the time of a 1024-scenario step. ``simulate`` therefore asks
glibc once per process (``mallopt``) to keep up to 256 MiB of freed memory for reuse instead. It is a
no-op elsewhere; set ``GRASPBRIDGE_NO_MALLOPT=1`` to skip it.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

import numpy as np

from .metrics import Metrics, MetricsAccumulator
from .model import Model, build_model
from .scenario import Scenario
from .state import State, initial_state
from .step import step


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


_MALLOC_TUNED = False
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc mallopt parameters


def keep_freed_memory() -> bool:
    """Ask glibc (once per process) to reuse freed large blocks instead of returning them to the kernel.
    Returns whether the setting is in effect."""
    global _MALLOC_TUNED
    if _MALLOC_TUNED:
        return True
    if not sys.platform.startswith("linux") or os.environ.get("GRASPBRIDGE_NO_MALLOPT"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    ok = mallopt(_M_MMAP_THRESHOLD, 256 << 20) == 1 and mallopt(_M_TRIM_THRESHOLD, 512 << 20) == 1
    _MALLOC_TUNED = ok
    return ok


def simulate(
    scenarios: Scenario | Sequence[Scenario],
    *,
    on_step: Callable[[Model, State], None] | None = None,
    record: bool = False,
) -> RunResult:
    """Build the batch, run every scenario for its duration, return the final state and metrics."""
    keep_freed_memory()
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
