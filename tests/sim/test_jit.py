"""The compiled simulation: the same code runs as plain Python, nothing of numba runs as Python
inside a run, and a read-only install still compiles."""

import json
import os
import subprocess
import sys

from sim.infra import jit as jit_module
from sim.model import build_model
from sim.run import Simulation, simulate
from sim.scenario import load_scenario

_SHORT = ["duration=1.6"]  # through approach and closing, into the lift


def test_numba_disable_jit_runs_the_same_code_as_plain_python():
    code = (
        "import json; from sim.run import simulate; from sim.scenario import load_scenario;"
        f"m = simulate(load_scenario('default', {_SHORT!r})).metrics[0];"
        "import sim.step; print(json.dumps([m.as_dict(), type(sim.step.scenario_step).__name__]))"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    plain, kind = json.loads(out.stdout)
    assert kind == "function"  # not a numba dispatcher: really plain Python
    compiled = simulate(load_scenario("default", _SHORT)).metrics[0].as_dict()
    assert compiled["final_phase"] == "lift" and compiled["close_time_s"] is not None
    for key, value in compiled.items():
        if isinstance(value, float):
            assert abs(plain[key] - value) < 1e-6, key  # compiled code contracts to fma
        else:
            assert plain[key] == value, key


def test_a_run_calls_no_python_while_it_runs():
    """Nothing of numba's runs as Python inside the run loop (the first kernel boxed each returned array
    through a Python callback): a signal handler that raises, as bridge.guard's does, could fire inside
    such a callback and surface as a SystemError instead of its own exception."""
    sim = Simulation(build_model(load_scenario("default")))
    sim.advance(140)  # next: the close phase, fingers and contacts, every branch of a busy step
    python_calls = []

    def hook(frame, event, arg):
        if event == "call":
            python_calls.append(frame.f_code.co_filename)

    sys.setprofile(hook)
    try:
        sim.advance(20)
    finally:
        sys.setprofile(None)
    assert python_calls and not [f for f in python_calls if "numba" in f], python_calls


def test_without_a_writable_cache_the_functions_still_compile(monkeypatch):
    import numba.core.caching

    def no_locator(self, py_func):
        raise RuntimeError(f"cannot cache function {py_func.__name__!r}: no locator available")

    monkeypatch.setattr(numba.core.caching.FunctionCache, "__init__", no_locator)

    def twice(x):
        return 2.0 * x

    compiled = jit_module.jit(twice)
    assert compiled(1.5) == 3.0 and compiled.signatures


def _in_fresh_process(code: str, cache: str) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    env.pop("NUMBA_DISABLE_JIT", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


_CACHED = (
    "import json, sim.run as r;"
    "print(json.dumps({f.py_func.__name__: bool(f._cache._cache_file._load_index())"
    " for f in r._entry_points()}))"
)


def test_a_first_compile_is_split_with_a_helper_and_leaves_everything_cached(tmp_path):
    """compile_simulation's helper process compiles the functions the run loop calls (typing it, not
    generating its code) and every entry point but the run loop (which this process compiles
    meanwhile); after compile_simulation a new process finds everything cached."""
    cache = str(tmp_path)
    _in_fresh_process("from sim.run import compile_all_but_the_run_loop as f; f()", cache)
    cached = json.loads(_in_fresh_process(_CACHED, cache))
    assert cached.pop("_run") is False and all(cached.values()), cached
    callee = "import sim.fingers as f; print(bool(f.close_fingers._cache._cache_file._load_index()))"
    assert _in_fresh_process(callee, cache) == "True"  # called by the run loop's step only
    _in_fresh_process("from sim.run import compile_simulation; compile_simulation()", cache)
    assert _in_fresh_process("from sim.run import needs_compile; print(needs_compile())", cache) == "False"
