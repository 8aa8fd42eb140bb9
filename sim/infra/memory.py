"""Opt-in allocator tuning for long, large-batch runs (a process-wide setting, never applied implicitly).

A step allocates its new state's arrays (hundreds of KiB each for large batches). glibc's malloc hands
blocks above its mmap threshold (128 KiB by default) back to the kernel on free, so every step would
page-fault fresh memory. :func:`keep_freed_memory` asks glibc (``mallopt``) to keep up to 256 MiB of
freed memory for reuse instead. Because it changes the whole process's allocator, the library never
calls it: entry points that run big batches do (``tools/bench_sim.py``, ``graspbridge sweep``). It is a
no-op off Linux/glibc and when ``GRASPBRIDGE_NO_MALLOPT`` is set.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc mallopt parameters
_tuned = False


def keep_freed_memory() -> bool:
    """Ask glibc (once per process) to reuse freed large blocks instead of returning them to the kernel.
    Returns whether the setting is in effect."""
    global _tuned
    if _tuned:
        return True
    if not sys.platform.startswith("linux") or os.environ.get("GRASPBRIDGE_NO_MALLOPT"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    _tuned = mallopt(_M_MMAP_THRESHOLD, 256 << 20) == 1 and mallopt(_M_TRIM_THRESHOLD, 512 << 20) == 1
    return _tuned
