"""Sweeps at scale: a grid of scenario parameters, expanded lazily, cut into chunks, run in order.

A sweep is a base scenario and a :class:`Grid` of axes (``object.mass`` over ``0.1, 0.5, 2``, ...). Its
points are the product of the axes in ``itertools.product`` order (the last axis varies fastest) and
are never held in memory: point ``i`` is decoded from its index (mixed radix), so a chunk is just an
index range, ``Chunk(index, start, stop)``, and a worker anywhere (this process, a pool process, a
Dask worker) rebuilds its scenarios from the :class:`SweepSpec` and that range.

:func:`run_chunk` runs one chunk as one batch (``sim.run.simulate``) and returns its rows already
formatted as CSV text, so every engine writes the same bytes. :func:`ordered` takes chunk futures from
any executor (``concurrent.futures`` or ``dask.distributed``) and yields their results in grid order,
keeping at most ``window`` chunks submitted or waiting to be written (the reorder buffer), so memory
is bounded by ``window`` chunks whatever the grid size.

A grid point that is not a valid scenario is not run: its row holds the grid values, the scenario
name and the error (naming the ``--grid`` option, not the file line of the base scenario), and it is
counted as invalid, not as a failure.

This module never imports ``bridge``.
"""

from __future__ import annotations

import csv
import io
import math
import queue
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from .infra.errors import ConfigError
from .scenario import Scenario, with_overrides

ERROR_COLUMN = "error"
MAX_ERRORS_KEPT = 10  # per chunk: the first invalid points' messages, for the summary


@dataclass(frozen=True)
class Axis:
    """One grid axis: a scenario key, its values, and the values as the user wrote them."""

    key: str
    values: tuple[Any, ...]
    texts: tuple[str, ...]

    def option(self, i: int) -> str:
        """``--grid key=text`` for value ``i``, as an error message names it."""
        return f"--grid {self.key}={self.texts[i]}"


@dataclass(frozen=True)
class Grid:
    """The product of its axes; no axes is one point (the base scenario)."""

    axes: tuple[Axis, ...] = ()

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.axes)

    @property
    def size(self) -> int:
        return math.prod(len(a.values) for a in self.axes)

    def digits(self, index: int) -> tuple[int, ...]:
        """The value index on each axis of point ``index`` (last axis fastest, as itertools.product)."""
        if not 0 <= index < self.size:
            raise IndexError(f"grid point {index} out of range 0..{self.size - 1}")
        out = []
        for axis in reversed(self.axes):
            index, d = divmod(index, len(axis.values))
            out.append(d)
        return tuple(reversed(out))

    def points(self, start: int, stop: int) -> Iterator[tuple[int, tuple[int, ...]]]:
        """``(index, digits)`` for points ``start <= index < stop``: decode ``start`` once, then count
        like an odometer (constant work per point, nothing materialised)."""
        stop = min(stop, self.size)
        if start >= stop:
            return
        digits = list(self.digits(start))
        radix = [len(a.values) for a in self.axes]
        for index in range(start, stop):
            yield index, tuple(digits)
            for j in range(len(digits) - 1, -1, -1):  # increment, carrying leftwards
                digits[j] += 1
                if digits[j] < radix[j]:
                    break
                digits[j] = 0

    def values(self, digits: Sequence[int]) -> dict[str, Any]:
        return {a.key: a.values[d] for a, d in zip(self.axes, digits, strict=True)}


@dataclass(frozen=True)
class Chunk:
    """Grid points ``start <= i < stop``; ``index`` is the chunk's place in the sweep."""

    index: int
    start: int
    stop: int

    @property
    def size(self) -> int:
        return self.stop - self.start


def chunks(size: int, chunk: int) -> Iterator[Chunk]:
    """Cut ``range(size)`` into chunks of ``chunk`` points (the last may be shorter)."""
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    for k, start in enumerate(range(0, size, chunk)):
        yield Chunk(k, start, min(start + chunk, size))


@dataclass(frozen=True)
class SweepSpec:
    """Everything a worker needs to run any chunk: small, picklable, the same for every chunk."""

    base: Scenario
    grid: Grid
    columns: tuple[str, ...]  # the CSV header: grid keys, the metrics' keys, then ``error``


@dataclass(frozen=True)
class ChunkResult:
    """One chunk's rows as CSV text (no header) and its counts."""

    chunk: Chunk
    text: str
    run: int  # scenarios simulated
    passed: int
    invalid: int  # grid points that are not a valid scenario (not run)
    errors: tuple[tuple[int, str], ...]  # (point index, message) of the first invalid points
    seconds: float  # wall time the worker spent on it
    cpu_seconds: float  # CPU time of the worker's process on it (less than ``seconds`` on a busy machine)

    @property
    def rows(self) -> int:
        return self.chunk.size


def point_name(base: Scenario, index: int) -> str:
    return f"{base.name}#{index}"


def metric_columns(base: Scenario) -> tuple[str, ...]:
    """The keys of ``Metrics.as_dict()``, in order, from a one-step run of ``base`` (the CSV header
    must be known before the first row, whatever the metrics are called)."""
    from .run import simulate

    try:
        probe = with_overrides(base, {"duration": base.dt}, where="probe")
    except ConfigError:  # a scenario that cannot be shortened: run it as it is
        probe = base
    (metrics,) = simulate([probe]).metrics
    return tuple(metrics.as_dict())


def make_spec(base: Scenario, grid: Grid) -> SweepSpec:
    metrics = metric_columns(base)
    columns = tuple(dict.fromkeys((*grid.keys, *metrics, ERROR_COLUMN)))
    return SweepSpec(base, grid, columns)


def explain(base: Scenario, grid: Grid, digits: Sequence[int], err: ConfigError) -> str:
    """One line for an invalid grid point, naming the ``--grid`` options at fault instead of where the
    base scenario's value came from: ``--grid object.mass=-1: must be > 0, got -1.0``;
    ``--grid object.radius=0.05: object.position: object starts below the ground (...)``."""
    parts = []
    by_key = {a.key: (a, d) for a, d in zip(grid.axes, digits, strict=True)}
    for e in getattr(err, "errors", None) or [err]:
        key, where = getattr(e, "key", None), getattr(e, "where", None)
        text = str(e)
        prefix = (f"{where}: " if where else "") + (f"{key}: " if key else "")
        problem = text[len(prefix) :] if prefix and text.startswith(prefix) else text
        if key in by_key:
            axis, d = by_key[key]
            parts.append(f"{axis.option(d)}: {problem}")
            continue
        # A check across keys (an object below the ground): name the options that break it alone,
        # else every option of the point.
        culprits = []
        for axis, d in by_key.values():
            try:
                with_overrides(base, {axis.key: axis.values[d]}, where="--grid")
            except ConfigError:
                culprits.append(axis.option(d))
        options = " ".join(culprits or [a.option(d) for a, d in by_key.values()]) or "--grid"
        parts.append(f"{options}: {key + ': ' if key else ''}{problem}")
    return "; ".join(parts)


def cell(value: Any) -> Any:
    """A CSV cell: lists joined with ``;``, booleans as 0/1, None empty."""
    if isinstance(value, (list, tuple)):
        return ";".join(str(x) for x in value)
    if isinstance(value, bool):
        return int(value)
    return value


def run_chunk(spec: SweepSpec, chunk: Chunk) -> ChunkResult:
    """Build the chunk's scenarios, run the valid ones as one batch, format every row (grid order)."""
    from .infra.memory import keep_freed_memory
    from .run import simulate

    began, cpu = time.perf_counter(), time.process_time()
    keep_freed_memory()  # a batch allocates large arrays every step: reuse them (once per process)
    base, grid = spec.base, spec.grid
    rows: list[dict[str, Any]] = []
    scenarios: list[Scenario] = []
    slots: list[int] = []  # row position of each scenario
    errors: list[tuple[int, str]] = []
    invalid = 0
    for index, digits in grid.points(chunk.start, chunk.stop):
        values = grid.values(digits)
        row: dict[str, Any] = {k: cell(v) for k, v in values.items()}
        name = point_name(base, index)
        try:
            scenario = with_overrides(base, {**values, "name": name}, where="--grid")
        except ConfigError as err:
            message = explain(base, grid, digits, err).replace("\n", "; ")
            row.update(scenario=name, **{ERROR_COLUMN: message})
            invalid += 1
            if len(errors) < MAX_ERRORS_KEPT:
                errors.append((index, message))
        else:
            slots.append(len(rows))
            scenarios.append(scenario)
        rows.append(row)
    passed = 0
    if scenarios:
        for slot, metrics in zip(slots, simulate(scenarios).metrics, strict=True):
            rows[slot].update({k: cell(v) for k, v in metrics.as_dict().items()})
            rows[slot][ERROR_COLUMN] = ""
            passed += bool(metrics.passed)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=spec.columns, lineterminator="\n")
    writer.writerows(rows)
    return ChunkResult(
        chunk=chunk,
        text=buf.getvalue(),
        run=len(scenarios),
        passed=passed,
        invalid=invalid,
        errors=tuple(errors),
        seconds=time.perf_counter() - began,
        cpu_seconds=time.process_time() - cpu,
    )


def header(spec: SweepSpec) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(spec.columns)
    return buf.getvalue()


class FutureLike(Protocol):
    """What :func:`ordered` needs of a future (``concurrent.futures.Future`` and dask's both have it)."""

    def result(self) -> Any: ...

    def add_done_callback(self, fn: Callable[[Any], None]) -> None: ...


def ordered(
    submit: Callable[[Chunk], FutureLike],
    work: Iterable[Chunk],
    window: int,
    *,
    on_submit: Callable[[Chunk, FutureLike], None] | None = None,
) -> Iterator[ChunkResult]:
    """Submit chunks and yield their results in the order of ``work`` (any chunks, in any order:
    a resumed sweep starts past its first chunk).

    At most ``window`` chunks are submitted and not yet taken by the caller at any time (running,
    queued, or finished and waiting for an earlier one): that is the reorder buffer, and the bound on
    memory. Each result the caller takes frees a place for the next chunk; with a window of two per
    worker, every worker has a chunk queued behind the one it runs. A chunk's exception is raised
    when its turn comes."""
    if window < 1:
        raise ValueError(f"window must be >= 1, got {window}")
    pending = iter(work)
    futures: dict[int, FutureLike] = {}  # by submission number
    finished: queue.SimpleQueue[int] = queue.SimpleQueue()
    done: set[int] = set()
    submitted = taken = 0
    exhausted = False

    def fill() -> None:
        nonlocal exhausted, submitted
        while not exhausted and len(futures) < window:
            chunk = next(pending, None)
            if chunk is None:
                exhausted = True
                return
            future = submit(chunk)
            futures[submitted] = future
            if on_submit is not None:
                on_submit(chunk, future)
            future.add_done_callback(lambda _f, k=submitted: finished.put(k))
            submitted += 1

    fill()
    while futures:
        while taken not in done:
            # A timeout keeps the wait interruptible (Ctrl-C) on every platform.
            try:
                k = finished.get(timeout=0.5)
            except queue.Empty:
                continue
            done.add(k)
        future = futures.pop(taken)
        done.discard(taken)
        taken += 1
        result = future.result()
        yield result
        fill()  # after the caller is done with it: at most ``window`` chunks held at any time


class ImmediateFuture:
    """A future already resolved: in-process execution behind the same interface as a pool's."""

    def __init__(self, fn: Callable[[], Any]):
        self._value: Any = None
        self._error: BaseException | None = None
        try:
            self._value = fn()
        except Exception as err:
            self._error = err

    def result(self) -> Any:
        if self._error is not None:
            raise self._error
        return self._value

    def add_done_callback(self, fn: Callable[[Any], None]) -> None:
        fn(self)


def in_process(spec: SweepSpec) -> Callable[[Chunk], ImmediateFuture]:
    """A ``submit`` for :func:`ordered` that runs each chunk here and now (use ``window=1``)."""
    return lambda chunk: ImmediateFuture(lambda: run_chunk(spec, chunk))


__all__ = [
    "Axis",
    "Chunk",
    "ChunkResult",
    "Grid",
    "ImmediateFuture",
    "SweepSpec",
    "chunks",
    "explain",
    "header",
    "in_process",
    "make_spec",
    "metric_columns",
    "ordered",
    "run_chunk",
    "worker_init",
]


def worker_init() -> None:
    """In a pool's worker process: the parent handles Ctrl-C and stops the workers itself (a terminal
    sends SIGINT to the whole process group, which would print a traceback per worker), and a worker
    that is told to stop dies at once."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
