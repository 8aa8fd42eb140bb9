"""The one decorator the simulation's compiled functions use.

Every physics function of ``sim`` is written once, as scalar code over one scenario, and compiled by
numba (``nopython``, ``cache=True``: compiled once per machine into ``__pycache__``, then loaded).
``NUMBA_DISABLE_JIT=1`` runs the very same functions as plain Python, for a debugger or a print.

Where numba finds no writable cache location (a read-only install without a home directory) it
refuses caching when the function is decorated; the function then compiles in every process instead
of failing to import (``NUMBA_CACHE_DIR`` moves the cache).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numba

# The compiled physics never allocates (its arrays come from Python), so it runs without numba's
# reference counting: with it, the atomic count updates on every array a function touches were half
# of a run's time (measured with perf), as the step passes whole states between its stages. The
# option is numba's own but private (``_nrt``); a compiled function that allocated would fail to
# compile ("NRT required but not enabled"), which the test suite would show at once.
_NO_NRT = {"_nrt": False}


_SIM = Path(__file__).resolve().parent.parent
_STAMP = "numba-sources.sha256"


def refresh_cache(root: Path = _SIM) -> bool:
    """Drop numba's cached code under ``root`` when any of its Python sources changed.

    numba checks only the source file of each cached function, not the files of the functions it
    calls; an edit to ``sim/forces.py`` would leave ``sim/run.py``'s cached run using the old forces.
    So the whole package's sources are hashed, and a changed hash empties the cache (it then
    compiles once). Returns whether it emptied it. Does nothing where the cache is not writable."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    stamp = root / "__pycache__" / _STAMP
    try:
        if stamp.is_file() and stamp.read_text() == digest.hexdigest():
            return False
        for cached in (*root.rglob("__pycache__/*.nbi"), *root.rglob("__pycache__/*.nbc")):
            cached.unlink()
        stamp.parent.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:  # a read-only install: its sources never change anyway
        return False
    return True


refresh_cache()


# LLVM optimisation level of the simulation's first compile. Measured with tools/bench_sim.py: level 1
# compiles about 2 s (12 %) faster than numba's default 3 and runs as fast (the step is scalar,
# branchy code that level 3's vectorisers do not help); level 0 runs 10x slower.
COMPILE_OPT = "1"


@contextmanager
def compile_level() -> Iterator[None]:
    """Compile at ``COMPILE_OPT`` inside (numba re-reads ``NUMBA_OPT`` at every compile); a
    ``NUMBA_OPT`` the user set wins. What is compiled inside is cached at that level."""
    if "NUMBA_OPT" in os.environ:
        yield
        return
    os.environ["NUMBA_OPT"] = COMPILE_OPT
    try:
        yield
    finally:
        os.environ.pop("NUMBA_OPT", None)


def jit(fn=None, *, inline: bool = False):
    """``fn`` compiled by numba (cached where possible); plain Python under NUMBA_DISABLE_JIT=1.

    ``@jit(inline=True)`` inlines the function into its callers (numba's IR inlining): for the step's
    stages, which take whole states (named tuples of arrays) that a real call would copy by value
    (inlined, a batch of 1024 runs about 2.5× faster)."""
    if fn is None:
        return lambda f: jit(f, inline=inline)
    options = {"nogil": True, "error_model": "numpy", "inline": "always" if inline else "never", **_NO_NRT}
    try:
        return numba.njit(cache=True, **options)(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(**options)(fn)


# Copies between small arrays. numba's slice assignment (``a[:] = b``) checks for overlap and may copy
# through a temporary, which costs more than the copy itself at these sizes; these are plain loops.


@jit
def copy1(dst, src):
    """``dst[:] = src`` for 1-D arrays of the same length."""
    for i in range(dst.shape[0]):
        dst[i] = src[i]


@jit
def copy2(dst, src):
    """``dst[:, :] = src`` for 2-D arrays of the same shape."""
    for i in range(dst.shape[0]):
        for j in range(dst.shape[1]):
            dst[i, j] = src[i, j]


@jit
def fill1(dst, value):
    """``dst[:] = value`` for a 1-D array."""
    for i in range(dst.shape[0]):
        dst[i] = value
