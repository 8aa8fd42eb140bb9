"""The one decorator the simulation's compiled functions use.

Every physics function of ``sim`` is written once, as scalar code over one scenario, and compiled by
numba (``nopython``, ``cache=True``: compiled once per machine into ``__pycache__``, then loaded).
``NUMBA_DISABLE_JIT=1`` runs the very same functions as plain Python, for a debugger or a print.

Where numba finds no writable cache location (a read-only install without a home directory) it
refuses caching when the function is decorated; the function then compiles in every process instead
of failing to import (``NUMBA_CACHE_DIR`` moves the cache).
"""

from __future__ import annotations

import numba


def jit(fn):
    """``fn`` compiled by numba (cached where possible); plain Python under NUMBA_DISABLE_JIT=1."""
    try:
        return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(nogil=True, error_model="numpy")(fn)


def compiled_anything(*functions) -> bool:
    """True when one of ``functions`` has been compiled or loaded in this process."""
    return any(getattr(f, "signatures", None) for f in functions)
