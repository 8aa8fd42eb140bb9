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


def _copy_inlined_ir_once() -> None:
    """Make numba's inlining copy a callee's IR in linear time (it copied it in quadratic time).

    ``@jit(inline=True)`` inlines at numba's IR level (``InlineWorker.inline_ir``), which copies the
    callee's IR twice with ``copy.deepcopy`` of one block at a time. Every variable of a block refers
    to the function's scope, which holds every variable of the function, so each block's copy copied
    the whole scope again: blocks × variables, for the step with all its stages inlined, twice per
    inlining. Measured: 4 s of the run loop's 16 s compile. Here the blocks of one IR are copied with
    one ``deepcopy`` memo, so the scope is copied once and the copies share it as the original blocks
    do; the inlined IR is the same. Does nothing if numba's inliner is not the one this was written
    for (then it only stays slower)."""
    import copy
    import types

    from numba.core import inline_closurecall as icc
    from numba.core import ir

    worker = getattr(icc, "InlineWorker", None)
    inline_ir = getattr(worker, "inline_ir", None)
    if inline_ir is None or getattr(icc, "copy", None) is not copy or getattr(inline_ir, "_one_memo", False):
        return
    memo: dict = {"scope": None, "memo": {}}

    def deepcopy(x, m=None):
        if m is None and isinstance(x, ir.Block):
            if memo["scope"] is not x.scope or id(x) in memo["memo"]:  # another IR, or this one again
                memo["scope"], memo["memo"] = x.scope, {}
            return copy.deepcopy(x, memo["memo"])
        return copy.deepcopy(x, m)

    shim = types.SimpleNamespace(deepcopy=deepcopy, copy=copy.copy)

    def patched(self, *args, **kwargs):
        icc.copy = shim
        try:
            return inline_ir(self, *args, **kwargs)
        finally:
            icc.copy = copy
            memo["scope"], memo["memo"] = None, {}

    patched._one_memo = True
    worker.inline_ir = patched


_copy_inlined_ir_once()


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


class _TypedError(Exception):
    """Raised after the type inference of :func:`compile_callees`: the function's own code is not wanted."""


def _typing_pipeline():
    """A numba compiler (``pipeline_class``) that runs the untyped passes and the type inference with
    the blocks in reverse order, and stops."""
    from numba.core import compiler, compiler_machinery, typed_passes

    @compiler_machinery.register_pass(mutates_CFG=False, analysis_only=True)
    class _Backwards(compiler_machinery.AnalysisPass):
        # numba's type inference goes through the blocks in the order of their labels, typing each
        # call once its arguments' types are known, and compiles a callee when it first types a call
        # to it; the labels are mirrored (the IR is typed and dropped, never lowered)
        _name = "graspbridge_blocks_backwards"

        def __init__(self):
            compiler_machinery.AnalysisPass.__init__(self)

        def run_pass(self, state):
            from numba.core import ir

            labels = sorted(state.func_ir.blocks)
            mirror = {label: labels[0] + labels[-1] - label for label in labels}
            for block in state.func_ir.blocks.values():
                term = block.terminator
                if isinstance(term, ir.Jump):
                    term.target = mirror[term.target]
                elif isinstance(term, ir.Branch):
                    term.truebr, term.falsebr = mirror[term.truebr], mirror[term.falsebr]
                for inst in block.find_exprs(op="phi"):
                    inst.incoming_blocks = [mirror[b] for b in inst.incoming_blocks]
            state.func_ir.blocks = {mirror[k]: v for k, v in state.func_ir.blocks.items()}
            return False

    @compiler_machinery.register_pass(mutates_CFG=False, analysis_only=True)
    class _Stop(compiler_machinery.AnalysisPass):
        _name = "graspbridge_stop_after_typing"

        def __init__(self):
            compiler_machinery.AnalysisPass.__init__(self)

        def run_pass(self, state):
            raise _TypedError

    class TypingOnly(compiler.CompilerBase):
        def define_pipelines(self):
            pm = compiler_machinery.PassManager("typing_only")
            pm.passes.extend(compiler.DefaultPassBuilder.define_untyped_pipeline(self.state).passes)
            pm.add_pass(_Backwards, "type the blocks last first")
            pm.add_pass(typed_passes.NopythonTypeInference, "nopython frontend")
            pm.add_pass(_Stop, "stop before lowering")
            pm.finalize()
            return [pm]

    return TypingOnly


def compile_callees(fn, *args) -> bool:
    """Compile (into the cache) the compiled functions that ``fn`` calls with ``args``, as compiling
    ``fn`` would, without generating ``fn``'s own code: numba's untyped passes (the inlining) and its
    type inference, which compiles each callee for the types it is called with, and no lowering.

    A helper process does this while another compiles ``fn`` itself (``sim.run``): numba compiles
    one function at a time per process, and ``fn``'s type inference compiles its callees first to
    last; this goes through them last to first, so the two meet in the middle, and the other process
    loads from the cache what this one compiled. Returns whether it got through the typing."""
    options = {"nogil": True, "error_model": "numpy", **_NO_NRT}
    typer = numba.njit(pipeline_class=_typing_pipeline(), **options)(fn.py_func)
    try:
        typer.compile(tuple(fn.typeof_pyval(a) for a in args))
    except _TypedError:
        return True
    return False
