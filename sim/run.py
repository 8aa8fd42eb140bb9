"""Running scenarios: ``simulate(scenarios)`` steps a batch to the end and evaluates it.

The whole run is compiled code: :class:`Simulation` enters it once per call of ``advance`` (a whole
run, or a chunk of steps when a caller wants rows as they come), and inside it every scenario steps,
its metrics are accumulated (``sim.metrics``) and, when asked, its trajectory is written into arrays
allocated up front. No Python runs between two steps.

All scenarios of a batch advance together; one whose ``duration`` is shorter than the others' (or one
that left physics, see ``sim.metrics``) is frozen after its last step: its state stops changing, ``t``
included. With ``record=True`` the stacked trajectory (initial state first) is returned; with
``on_chunk(model, rows)`` the rows of every chunk of ``chunk`` steps are handed over as they are
computed (a ``Trajectory`` of that chunk's rows), which is how the CSV log and progress read them.

Memory: ``simulate`` does not touch the process's allocator; a caller running big batches may call
``sim.infra.memory.keep_freed_memory()`` first (the benchmark and ``graspbridge sweep`` do).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import metrics
from .infra.jit import compile_callees, compile_level, copy1, copy2, jit
from .metrics import ACC_DTYPE, Metrics
from .model import Model, build_model
from .names import JOINTS, PARTICLES
from .scenario import Scenario
from .sensed import Sensed, as_sensed, no_sensing
from .state import State, copy_scenario, initial_state, new_state
from .step import Scratch, new_scratch, scenario_step


class Trajectory(NamedTuple):
    """Stacked states: ``S`` rows (the whole run: initial state first, S = steps + 1)."""

    t: np.ndarray  # (S, B) s
    phase: np.ndarray  # (S, B) int8 index into names.PHASES
    q: np.ndarray  # (S, B, 25) names.JOINTS order
    pos: np.ndarray  # (S, B, 16, 3) m, names.PARTICLES order
    contact: np.ndarray  # (S, B, 16) bool, State.collided


def new_trajectory(rows: int, batch: int) -> Trajectory:
    n = len(PARTICLES)
    return Trajectory(
        np.empty((rows, batch)),
        np.empty((rows, batch), dtype=np.int8),
        np.empty((rows, batch, len(JOINTS))),
        np.empty((rows, batch, n, 3)),
        np.empty((rows, batch, n), dtype=np.bool_),
    )


def _slice(traj: Trajectory, start: int, stop: int) -> Trajectory:
    """Rows ``start .. stop − 1`` (views, contiguous like the whole)."""
    return Trajectory(*(a[start:stop] for a in traj))


@jit
def _record(rec, row, s, b):
    rec.t[row, b] = s.t[b]
    rec.phase[row, b] = s.phase[b]
    copy1(rec.q[row, b], s.q[b])
    copy2(rec.pos[row, b], s.pos[b])
    copy1(rec.contact[row, b], s.collided[b])


@jit
def _start(par, s, acc):
    for b in range(par.shape[0]):
        metrics.start(acc[b], par[b], s, b)


@jit
def _run(par, s, n, acc, k0, k1, w, rec, record, motion, sensed):
    """Steps ``k0 .. k1 − 1`` of every scenario, from ``s``; the states alternate between ``s`` and
    ``n`` (the last one is in ``n`` if the count is odd). Row ``k − k0`` of ``rec`` gets the state after
    step ``k`` when ``record``; row ``k − k0`` of ``motion`` (its last row beyond it) is the recorded
    pose step ``k`` follows (``motion`` None: a batch without recordings, compiled without their
    branches); ``sensed`` (``sim.sensed.Sensed``, or None likewise): what the physical hand senses,
    the same for every step of the call."""
    for b in range(par.shape[0]):
        p, a = par[b], acc[b]
        x, y = s, n
        for k in range(k0, k1):
            live = k < p.steps and a.diverged_at < 0
            if live:
                if motion is None:
                    scenario_step(p, x, y, b, w, None, sensed)
                else:
                    scenario_step(p, x, y, b, w, motion[min(k - k0, motion.shape[0] - 1), b], sensed)
                live = metrics.update(a, p, x, y, b, k + 1)
            if not live:  # finished, or it left physics: it stops at its last sound state
                copy_scenario(x, y, b)  # (one call site: each one is inlined, and compiled, anew)
            if record:
                _record(rec, k - k0, y, b)
            x, y = y, x


class Simulation:
    """A batch being run: its model, its current state and the metrics so far.

    ``advance(k)`` runs k steps of every scenario in compiled code. The states alternate between two
    buffers, so a ``state`` read before ``advance`` is overwritten by the step after next: copy what
    must be kept (``metrics()`` and ``final`` need nothing kept).
    """

    def __init__(self, model: Model):
        self.model = model
        self.initial = initial_state(model)
        self.state = new_state(model.batch)
        for a, b in zip(self.state, self.initial, strict=True):
            a[...] = b
        self._other: State = new_state(model.batch)
        self._scratch: Scratch = new_scratch()
        self.acc = np.zeros(model.batch, dtype=ACC_DTYPE).view(np.recarray)
        _start(model.par, self.state, self.acc)
        self.steps_done = 0
        self._empty = new_trajectory(0, model.batch)

    @property
    def total_steps(self) -> int:
        """The longest scenario's number of steps."""
        return int(self.model.steps.max())

    def advance(
        self,
        steps: int = 1,
        record: Trajectory | None = None,
        motion: np.ndarray | None = None,
        sensed: Sensed | None = None,
    ) -> None:
        """Run ``steps`` more steps of every scenario (rows 0 .. steps − 1 of ``record``, if given).

        ``motion`` ``(steps, B, 25)``: the recorded pose each step follows, for a recording that
        arrives as it runs (a live stream); by default the model's own recording. ``sensed``: what a
        physical hand driven from this simulation senses (``sim.sensed``), for each of the steps."""
        if sensed is not None:
            sensed = as_sensed(sensed, self.model.batch)
        k0 = self.steps_done
        if motion is None and self.model.motion is not None:
            motion = self.model.motion[k0 : k0 + steps]
            if motion.shape[0] == 0:  # past the recording's end: its last pose holds
                motion = self.model.motion[-1:]
        _run(
            self.model.par, self.state, self._other, self.acc, k0, k0 + steps, self._scratch,
            self._empty if record is None else record, record is not None, motion, sensed,
        )  # fmt: skip
        if steps % 2:
            self.state, self._other = self._other, self.state
        self.steps_done += steps

    def metrics(self) -> list[Metrics]:
        """The evaluation of every scenario over the steps run so far."""
        return metrics.finish(self.model, self.acc.copy().view(np.recarray), self.state)


@dataclass(frozen=True, eq=False)
class RunResult:
    model: Model
    initial: State
    final: State
    metrics: list[Metrics]  # one per scenario, batch order
    trajectory: Trajectory | None  # only with record=True


def simulate(
    scenarios: Scenario | Sequence[Scenario],
    *,
    record: bool = False,
    on_chunk: Callable[[Model, Trajectory], None] | None = None,
    chunk: int = 500,
) -> RunResult:
    """Build the batch, run every scenario for its duration, return the final state and metrics.

    ``record``: return the whole trajectory; ``on_chunk(model, rows)``: called after every ``chunk``
    steps with their rows (a log, progress). Without either the run is one compiled call."""
    sim = Simulation(build_model(scenarios))
    total, batch = sim.total_steps, sim.model.batch
    whole = new_trajectory(total + 1, batch) if record else None
    if whole is not None:
        _record_initial(whole, sim.initial)
    if on_chunk is None:
        sim.advance(total, None if whole is None else _slice(whole, 1, total + 1))
    else:
        buffer = new_trajectory(min(chunk, total), batch) if whole is None else None
        while sim.steps_done < total:
            k0 = sim.steps_done
            n = min(chunk, total - k0)
            rows = _slice(buffer, 0, n) if whole is None else _slice(whole, k0 + 1, k0 + 1 + n)
            sim.advance(n, rows)
            on_chunk(sim.model, rows)
    return RunResult(sim.model, sim.initial, sim.state, sim.metrics(), whole)


def _record_initial(traj: Trajectory, s: State) -> None:
    traj.t[0], traj.phase[0], traj.q[0], traj.pos[0], traj.contact[0] = s.t, s.phase, s.q, s.pos, s.collided


def _entry_points() -> tuple:
    from .kinematics import _euler_batch, _fk_batch
    from .metrics import _end_of_holding
    from .state import _start_batch

    return (_run, _start, _start_batch, _fk_batch, _euler_batch, _end_of_holding)


def needs_compile(motion: bool = False, sensed: bool = False) -> bool:
    """True when this process's first simulation will compile (numba's cache, in ``sim/__pycache__``
    or its user-wide cache where that is not writable, has no entry for one of the run's compiled
    entry points; ``motion``: for a batch with a recording, ``sensed``: for a simulation that drives
    a physical hand and takes its input, whose run loops are compiled apart). A caller can say so
    before the pause."""
    for fn in _entry_points():
        try:  # numba's own index: empty when missing or written for another version of the source
            if fn is _run:
                if not any(_run_kind(sig) == (motion, sensed) for sig in _run_signatures()):
                    return True
            elif not getattr(fn, "signatures", None) and not fn._cache._cache_file._load_index():
                return True
        except Exception:  # pragma: no cover - numba internals changed, or no cache: don't announce
            return False
    return False


def _run_signatures() -> list:
    """The argument types ``_run`` is compiled for, in this process or in the cache."""
    return [*_run.signatures, *(key[0] for key in _run._cache._cache_file._load_index())]


def _run_kind(signature) -> tuple[bool, bool]:
    """Whether a signature of ``_run`` follows a recording and takes a physical hand's input (its
    last two arguments: an array or a Sensed, or None)."""
    return str(signature[-2]) != "none", str(signature[-1]) != "none"


def compile_simulation(motion: bool = False, sensed: bool = False) -> float:
    """Compile (or load) everything a run needs, now; returns the seconds it took.

    numba compiles one function at a time in a process. Where the cache is empty and a second core
    is free, this process compiles the run loop, the biggest, while a helper process compiles the
    functions the run loop calls (it types the run loop, which compiles each callee, and stops before
    generating the loop's code; it goes through the callees last to first, this process first to
    last, and each loads from the cache what the other compiled), then the other entry points (the
    start, the metrics, the kinematics used by the model), which this process then loads. If the
    helper fails, this process compiles what is missing itself. ``motion``: the run loop of a batch
    with a recording (numba compiles it apart from the planner's, without the recording's branches);
    ``sensed``: the run loop of a simulation that takes a physical hand's input (``sim.sensed``)."""
    start = time.perf_counter()
    with compile_level():
        split = needs_compile(motion, sensed) and _free_cores() > 1
        helper = _compile_helper(motion, sensed) if split else None
        try:
            if helper is not None:  # the run loop first (no model: it would compile the kinematics)
                _compile_run_loop(_run_loop_args(_placeholder_par(), motion, sensed))
                try:
                    helper.wait(timeout=_HELPER_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    pass  # it is killed below; what it did not cache is compiled here
            sc = _warm_up_scenario(motion)
            if sensed:
                sim = Simulation(build_model(sc))
                sim.advance(1, sensed=no_sensing(1))
                sim.metrics()
            else:
                simulate(sc, record=True)
        finally:
            if helper is not None and helper.poll() is None:
                helper.kill()
                helper.wait()
    return time.perf_counter() - start


_HELPER_TIMEOUT_S = 120.0


def compile_all_but_the_run_loop(motion: bool = False, sensed: bool = False) -> None:
    """The helper's part of :func:`compile_simulation` (run in its own process): the functions the
    run loop calls, by typing the run loop (its own code is the main process's part), then the other
    entry points (the start, the metrics, the kinematics used by the model)."""
    with compile_level():
        compile_callees(_run, *_run_loop_args(_placeholder_par(), motion, sensed))
        Simulation(build_model(_warm_up_scenario(motion))).metrics()


def _placeholder_par() -> np.recarray:
    """One scenario's parameters, of the type a model's have (unset: for compiling)."""
    from .model import PARAM_DTYPE

    return np.recarray(1, dtype=PARAM_DTYPE)


def _warm_up_scenario(motion: bool = False) -> Scenario:
    from .scenario import load_scenario, with_overrides

    values = {"duration": 0.02, **({"motion.file": "grasp_joints.csv"} if motion else {})}
    return with_overrides(load_scenario("default"), values)


def _run_loop_args(par: np.recarray, motion: bool = False, sensed: bool = False) -> tuple:
    """Arguments of ``_run`` for zero steps over placeholder states, of the types a run passes it
    (with or without recordings, with or without a physical hand's input)."""
    batch = par.shape[0]
    s, n = new_state(batch), new_state(batch)
    acc = np.zeros(batch, dtype=ACC_DTYPE).view(np.recarray)
    rec = new_trajectory(0, batch)
    m = np.zeros((1, batch, len(JOINTS))) if motion else None
    z = no_sensing(batch) if sensed else None
    return (par, s, n, acc, 0, 0, new_scratch(), rec, False, m, z)


def _compile_run_loop(args: tuple) -> None:
    """Compile ``_run`` alone: zero steps (nothing else is called)."""
    _run(*args)


def _free_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def _compile_helper(motion: bool, sensed: bool) -> subprocess.Popen | None:
    """Start the helper process, or None if it cannot start (this process then compiles it all)."""
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (root, os.environ.get("PYTHONPATH")))))
    code = f"from sim.run import compile_all_but_the_run_loop as f; f({motion}, {sensed})"
    try:
        return subprocess.Popen(
            [sys.executable, "-c", code],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    except OSError:
        return None
