"""sim.sweep: the lazy grid, chunks, the ordered stream with its bounded buffer, and one chunk's rows."""

import csv
import io
import itertools
import random
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from sim.run import simulate
from sim.scenario import load_scenario, with_overrides
from sim.sweep import (
    Axis,
    Chunk,
    Grid,
    chunks,
    explain,
    header,
    in_process,
    make_spec,
    metric_columns,
    ordered,
    run_chunk,
)


def axis(key, *values):
    return Axis(key, tuple(values), tuple(str(v) for v in values))


GRID = Grid((axis("a", 1, 2), axis("b", "x", "y", "z"), axis("c", 0.1, 0.2, 0.3, 0.4)))


def test_points_are_itertools_product_order_for_every_range():
    expected = list(itertools.product(*(a.values for a in GRID.axes)))
    assert GRID.size == len(expected) == 24
    for start in range(GRID.size + 1):
        for stop in range(start, GRID.size + 2):
            got = [(i, tuple(GRID.values(d).values())) for i, d in GRID.points(start, stop)]
            assert got == list(enumerate(expected))[start:stop]


def test_a_huge_grid_is_never_materialised():
    big = Grid(tuple(axis(f"k{j}", *range(1000)) for j in range(4)))  # 10^12 points
    assert big.size == 10**12
    t0 = time.perf_counter()
    last = list(big.points(10**12 - 2, 10**12 + 5))
    assert time.perf_counter() - t0 < 0.1
    assert last == [(10**12 - 2, (999, 999, 999, 998)), (10**12 - 1, (999, 999, 999, 999))]
    assert big.digits(1001) == (0, 0, 1, 1)
    with pytest.raises(IndexError):
        big.digits(10**12)


def test_no_axes_is_one_point():
    assert Grid().size == 1 and list(Grid().points(0, 5)) == [(0, ())]


def test_chunks_cover_the_grid_exactly():
    got = list(chunks(10, 4))
    assert got == [Chunk(0, 0, 4), Chunk(1, 4, 8), Chunk(2, 8, 10)]
    assert [c.size for c in got] == [4, 4, 2]
    assert list(chunks(0, 4)) == []
    with pytest.raises(ValueError):
        list(chunks(10, 0))


def test_ordered_yields_in_chunk_order_with_at_most_window_outstanding():
    rng = random.Random(3)
    delays = [rng.uniform(0, 0.01) for _ in range(60)]
    outstanding, peak, lock = [0], [0], threading.Lock()

    def work(chunk):
        time.sleep(delays[chunk.index])
        return chunk.index

    with ThreadPoolExecutor(4) as pool:

        def submit(chunk):
            with lock:
                outstanding[0] += 1
                peak[0] = max(peak[0], outstanding[0])
            return pool.submit(work, chunk)

        got = []
        for result in ordered(submit, chunks(60, 1), window=6):
            with lock:
                outstanding[0] -= 1
            got.append(result)
    assert got == list(range(60))
    assert peak[0] == 6  # the window was used, and never exceeded


def test_ordered_resumes_past_the_first_chunk():
    with ThreadPoolExecutor(2) as pool:
        work = itertools.islice(chunks(20, 2), 4, None)  # a sweep resumed at row 8
        got = [c.index for c in ordered(lambda c: pool.submit(lambda: c), work, window=3)]
    assert got == [4, 5, 6, 7, 8, 9]


def test_ordered_submits_lazily_and_raises_a_chunks_error_in_its_turn():
    submitted = []

    def submit(chunk):
        submitted.append(chunk.index)
        fut = ThreadPoolExecutor(1).submit(lambda: 1 / (chunk.index - 2))
        return fut

    stream = ordered(submit, chunks(10**9, 1), window=3)  # a billion chunks: never listed
    assert next(stream) == -0.5 and next(stream) == -1.0
    with pytest.raises(ZeroDivisionError):
        next(stream)
    assert len(submitted) <= 6


@pytest.fixture(scope="module")
def base():
    return with_overrides(load_scenario("default"), {"duration": 0.5}, where="test")


def test_the_header_is_the_metrics_own_keys(base):
    (m,) = simulate([base]).metrics
    assert metric_columns(base) == tuple(m.as_dict())
    spec = make_spec(base, Grid((axis("object.mass", 0.5),)))
    assert spec.columns == ("object.mass", *m.as_dict(), "error")
    assert header(spec) == ",".join(spec.columns) + "\n"


def test_a_chunk_writes_the_same_rows_however_the_grid_is_cut(base):
    grid = Grid((axis("object.radius", 0.03, 0.05), axis("object.mass", 0.5, -1, 2)))
    spec = make_spec(base, grid)
    whole = run_chunk(spec, Chunk(0, 0, 6))
    parts = [run_chunk(spec, c) for c in chunks(6, 4)]
    assert "".join(p.text for p in parts) == whole.text
    rows = list(csv.DictReader(io.StringIO(header(spec) + whole.text)))
    assert [r["scenario"] for r in rows] == [f"{base.name}#{i}" for i in range(6)]
    # radius 0.05 starts below the ground (base y = 0.04); mass -1 is never valid
    assert (whole.run, whole.invalid, whole.rows) == (2, 4, 6)
    valid = [r for r in rows if not r["error"]]
    assert [(r["object.radius"], r["object.mass"]) for r in valid] == [("0.03", "0.5"), ("0.03", "2")]
    assert whole.passed == sum(r["passed"] == "1" for r in valid)
    for r in rows:
        if r["error"]:
            assert r["passed"] == ""  # not run: neither passed nor failed
    assert rows[1]["error"] == "--grid object.mass=-1: must be > 0, got -1.0"
    assert rows[3]["error"].startswith("--grid object.radius=0.05: object.position: object starts below")
    assert [i for i, _ in whole.errors] == [1, 3, 4, 5]


def test_an_invalid_point_names_the_grid_option_not_the_base_file_line(base):
    grid = Grid((axis("object.mass", 2), axis("object.radius", 0.06)))
    try:
        with_overrides(base, {"object.mass": 2, "object.radius": 0.06}, where="--grid")
    except Exception as err:
        assert ".yaml" in str(err)  # what the scenario loader says: the base file's line
        message = explain(base, grid, (0, 0), err)
    # the culprit is the radius (alone it breaks the check), not the mass
    assert message.startswith("--grid object.radius=0.06: object.position: object starts below the ground")
    assert "yaml" not in message and "object.mass" not in message


def test_in_process_runs_each_chunk_when_submitted(base):
    spec = make_spec(base, Grid((axis("object.mass", 0.5, 1, 2),)))
    got = list(ordered(in_process(spec), chunks(3, 2), window=1))
    assert [r.chunk for r in got] == [Chunk(0, 0, 2), Chunk(1, 2, 3)] and sum(r.run for r in got) == 3


def test_sim_sweep_never_imports_bridge():
    code = "import sys, sim.sweep; print(sorted(m for m in sys.modules if m.split('.')[0] == 'bridge'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
