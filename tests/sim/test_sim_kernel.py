"""The compiled step (sim.kernel) computes what the numpy reference (sim.step.step_numpy) computes.

Every field of the state after one step is compared, from every state of the reference's own
trajectory of each shipped scenario, one by one and as a mixed batch; then whole runs are compared by
their metrics. Flags and phases must be equal, numbers equal to rounding (the two sum in different
orders in a few places).
"""

from dataclasses import fields

import numpy as np
import pytest

from sim import backend, kernel
from sim.infra.errors import ConfigError
from sim.infra.paths import config_dir
from sim.model import build_model
from sim.run import simulate
from sim.scenario import load_scenario, with_overrides
from sim.state import State, initial_state
from sim.step import step, step_numpy

pytestmark = pytest.mark.skipif(not kernel.available(), reason="numba is not installed")

SHIPPED = sorted(p.stem for p in (config_dir() / "scenarios").glob("*.yaml"))
EXACT = {"phase", "collided", "inst", "ground_on"}


def _variants() -> list:
    """Shipped scenarios plus the switches the shipped ones leave at their defaults."""
    base = load_scenario("default")
    extra = [
        with_overrides(
            base, {"name": "paper-rot", "rotation": "paper", "object.position": [0.06, 0.04, 0.3]}
        ),
        with_overrides(base, {"name": "paper-ground", "ground": "paper"}),
        with_overrides(base, {"name": "carry", "hand.carry_to": [0.1, 0.3, 0.1]}),
        with_overrides(base, {"name": "behind", "object.position": [0.0, 0.04, -0.3]}),
        with_overrides(base, {"name": "frictionless", "ground_spring.friction": 0.0, "object.mass": 2.0}),
    ]
    return [load_scenario(n) for n in SHIPPED] + extra


def _assert_same(a: State, b: State, where: str) -> None:
    for f in fields(State):
        x, y = np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name))
        assert x.shape == y.shape, f"{where}: {f.name} shape {x.shape} vs {y.shape}"
        if f.name in EXACT:
            assert np.array_equal(x, y), f"{where}: {f.name} differs"
        else:
            np.testing.assert_allclose(
                x, y, rtol=1e-9, atol=1e-12, equal_nan=True, err_msg=f"{where}: {f.name}"
            )


def _reference_trajectory(model, steps: int) -> list[State]:
    states = [initial_state(model)]
    for _ in range(steps):
        states.append(step_numpy(model, states[-1]))
    return states


@pytest.mark.parametrize("sc", _variants(), ids=lambda sc: sc.name)
def test_every_step_of_the_reference_trajectory_agrees(sc):
    model = build_model(sc)
    states = _reference_trajectory(model, sc.steps)
    phases = set()
    for i, s in enumerate(states[:-1]):
        new = kernel.step(model, s)
        _assert_same(new, states[i + 1], f"{sc.name} step {i + 1}")
        phases.add(int(new.phase[0]))
    assert len(phases) >= 3  # the run went through approach, close and beyond: every branch was compared


def test_a_mixed_batch_agrees_step_by_step():
    scenarios = _variants()
    model = build_model(scenarios)
    states = _reference_trajectory(model, max(sc.steps for sc in scenarios))
    for i, s in enumerate(states[:-1]):
        _assert_same(kernel.step(model, s), states[i + 1], f"batch step {i + 1}")


def test_whole_runs_give_the_same_metrics():
    scenarios = _variants()
    fast = simulate(scenarios, backend="compiled")
    ref = simulate(scenarios, backend="numpy")
    for a, b in zip(fast.metrics, ref.metrics, strict=True):
        da, db = a.as_dict(), b.as_dict()
        for key, value in db.items():
            if isinstance(value, float):
                assert da[key] == pytest.approx(value, rel=1e-6, abs=1e-9), (a.scenario, key)
            else:
                assert da[key] == value, (a.scenario, key)
    _assert_same(fast.final, ref.final, "final state")


def test_a_state_of_plain_arrays_is_accepted():
    """A State made of ordinary (B, N, 3) arrays, not the step's component-first views."""
    model = build_model(load_scenario("default"))
    s = initial_state(model)
    for _ in range(120):
        s = step_numpy(model, s)
    plain = State(**{f.name: np.array(getattr(s, f.name), copy=True) for f in fields(State)})
    _assert_same(kernel.step(model, plain), step_numpy(model, plain), "plain arrays")


def test_the_kernel_step_is_pure():
    model = build_model(load_scenario("release"))
    s = initial_state(model)
    for _ in range(200):
        s = kernel.step(model, s)
    before = {f.name: np.array(getattr(s, f.name), copy=True) for f in fields(State)}
    kernel.step(model, s)
    for name, value in before.items():
        assert np.array_equal(getattr(s, name), value, equal_nan=True), name


def test_backend_choice(monkeypatch):
    monkeypatch.delenv(backend.ENV, raising=False)
    assert backend.resolve() == "compiled"
    assert backend.step_function("numpy") is step_numpy
    assert backend.step_function("compiled") is kernel.step
    monkeypatch.setenv(backend.ENV, "numpy")
    assert backend.step_function() is step_numpy
    model = build_model(load_scenario("default"))
    s0 = initial_state(model)
    _assert_same(step(model, s0), step_numpy(model, s0), "sim.step.step with GRASPBRIDGE_SIM_BACKEND=numpy")
    monkeypatch.setenv(backend.ENV, "fortran")
    with pytest.raises(ConfigError, match="GRASPBRIDGE_SIM_BACKEND: unknown simulation backend 'fortran'"):
        simulate(load_scenario("default"))


def test_compiled_without_numba_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(kernel, "numba", None)
    assert backend.resolve("auto") == "numpy"
    with pytest.raises(ConfigError, match="needs numba"):
        backend.resolve("compiled")


# The pieces, on random inputs: cases whole runs rarely reach (a contact inside a large finger step,
# gimbal lock, a target straight behind the palm).


def _fast_hand_model(n: int, rate: float, radius: float):
    values = {"hand.finger_rate": rate, "object.radius": radius, "object.position": [0.0, radius, 0.3]}
    return build_model([with_overrides(load_scenario("default"), values)] * n)


# n: the reference's dense (n <= 16) and sparse paths; a small ball and a whole radian per step: a
# phalanx would sweep through the ball inside one step (the contact is at neither end of the sweep)
@pytest.mark.parametrize(("n", "rate", "radius"), [(8, 25.0, 0.04), (64, 25.0, 0.04), (64, 100.0, 0.005)])
def test_finger_closing_agrees_on_random_poses(n, rate, radius):
    from sim import fingers

    rng = np.random.default_rng(n)
    model = _fast_hand_model(n, rate, radius)
    packed = kernel._packed(model)
    fq = model.joint_rest + rng.uniform(0.0, 1.0, (n, 19)) * (model.joint_max - model.joint_rest)
    fq[:, 1::4] = model.joint_rest[:, 1::4]  # abduction at rest (the packed frames) ...
    fq[:3, 1] += 0.1  # ... except a few (frames computed from the angle)
    collided = rng.uniform(size=(n, 16)) < 0.15
    done = fingers.done_levels(model, collided, fq)
    # object centres around the fingers, in the palm frame
    obj_local = np.stack([rng.uniform(-0.06, 0.06, n), rng.uniform(0.0, 0.14, n), rng.uniform(0.0, 0.1, n)])
    q_ref, local_ref = fingers.close_fingers(model, fq, done, obj_local)
    q_k = fq.copy()
    local_k = np.zeros((3, n, 15))
    done_k = np.empty((3, 5), dtype=bool)
    work = np.empty((kernel.WORK_ROWS, 3))
    for b in range(n):
        kernel._done_levels(collided, fq, packed.finger, b, done_k)
        assert np.array_equal(done_k, done[:, b]), b
        kernel._close_fingers(
            packed.finger, packed.base_rot, fq, b, done_k, obj_local[:, b].copy(), q_k, local_k, b, work
        )
    np.testing.assert_allclose(q_k, q_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(local_k, local_ref, rtol=0, atol=1e-12)
    assert (q_ref != fq).any(axis=1).sum() > n // 2  # most of them moved


def test_palm_turning_agrees_on_random_frames_and_targets():
    from sim import aim
    from sim.kinematics import euler_to_matrix, matrix_to_euler

    rng = np.random.default_rng(7)
    n = 200
    euler = rng.uniform(-np.pi, np.pi, (n, 3))
    euler[:, 0] /= 2
    euler[:10, 0] = np.pi / 2  # gimbal lock
    rot = np.ascontiguousarray(euler_to_matrix(euler).transpose(1, 2, 0))
    palm = rng.uniform(-0.2, 0.2, (3, n))
    obj = palm + rng.normal(size=(3, n)) * 0.3
    obj[:, 10:20] = palm[:, 10:20] - 0.3 * rot[:, 2, 10:20]  # straight behind the palm
    obj[:, 20:25] = palm[:, 20:25]  # nothing to aim at
    obj[1, 25:30] = palm[1, 25:30] + 1e-10  # level with the palm (Algorithm 4 leaves palm_rx alone)
    step_angle = np.full(n, 0.1)
    rot_ref, turned_ref = aim.aim_step(rot, palm, obj, step_angle)
    rot_k = rot.copy()
    for b in range(n):
        assert kernel._aim_step(rot_k, b, palm[:, b].copy(), obj[:, b].copy(), 0.1) == turned_ref[b], b
    np.testing.assert_allclose(rot_k, rot_ref, rtol=0, atol=1e-12)
    euler_k = np.empty((n, 3))
    for b in range(n):
        kernel._matrix_to_euler(rot, b, euler_k)
    np.testing.assert_allclose(euler_k, matrix_to_euler(rot.transpose(2, 0, 1)), rtol=0, atol=1e-12)
    # Algorithm 4 (rotation: paper)
    fwd = rng.normal(size=(3, n))
    fwd /= np.linalg.norm(fwd, axis=0)
    euler_ref, rot_p_ref = aim.paper_step(euler, fwd, palm, obj, step_angle)
    euler_p, rot_p = euler.copy(), np.empty((3, 3, n))
    for b in range(n):
        changed = kernel._paper_step(
            euler_p, b, fwd[:, b].copy(), palm[:, b].copy(), obj[:, b].copy(), 0.1, rot_p
        )
        assert changed == (euler_ref[b] != euler[b]).any(), b
    np.testing.assert_allclose(euler_p, euler_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rot_p, rot_p_ref, rtol=0, atol=1e-12)


def test_needs_compile_reads_numbas_cache_index(tmp_path):
    """A fresh process with an empty numba cache would compile; with this checkout's cache (written
    by the runs above) it loads; once compiled in a process it never compiles again."""
    import os
    import subprocess
    import sys

    model = build_model(load_scenario("default"))
    kernel.step(model, initial_state(model))
    assert not kernel.needs_compile()
    probe = [sys.executable, "-c", "from sim import kernel; print(kernel.needs_compile())"]

    def ask(**env) -> str:
        out = subprocess.run(probe, env={**os.environ, **env}, capture_output=True, text=True, check=True)
        return out.stdout.strip()

    assert ask(NUMBA_CACHE_DIR=str(tmp_path)) == "True"
    if os.access(kernel.__file__, os.W_OK):  # the cache lives beside the source when it can
        assert ask() == "False"


def test_the_compiled_step_calls_no_python_while_it_runs():
    """Nothing of numba's runs as Python inside a step (it used to box each returned array through a
    Python callback): a signal handler that raises, as bridge.guard's does, could fire inside such a
    callback and surface as a SystemError instead of its own exception."""
    import sys

    model = build_model(load_scenario("default"))
    s = initial_state(model)
    for _ in range(150):  # in the close phase: fingers, contacts, every branch of a busy step
        s = kernel.step(model, s)
    python_calls = []

    def hook(frame, event, arg):
        if event == "call":
            python_calls.append(frame.f_code.co_filename)

    sys.setprofile(hook)
    try:
        kernel.step(model, s)
    finally:
        sys.setprofile(None)
    assert python_calls and not [f for f in python_calls if "numba" in f], python_calls


def test_without_a_writable_cache_the_kernel_still_compiles(monkeypatch):
    import numba.core.caching

    def no_locator(self, py_func):
        raise RuntimeError(f"cannot cache function {py_func.__name__!r}: no locator available")

    monkeypatch.setattr(numba.core.caching.FunctionCache, "__init__", no_locator)

    def twice(x):
        return 2.0 * x

    compiled = kernel._jit(twice)
    assert compiled(1.5) == 3.0 and compiled.signatures


# Random scenarios over the whole parameter space: both backends, step by step, from the same states.


def _random_scenarios(n: int, seed: int) -> list:
    """``n`` valid random variations of the default scenario (a fixed seed: the same every run)."""
    rng = np.random.default_rng(seed)
    base = load_scenario("default")
    out = []
    while len(out) < n:
        radius = rng.uniform(0.012, 0.06)
        dt = float(rng.choice([0.005, 0.01, 0.02]))
        ahead = rng.uniform() < 0.8  # mostly in reach ahead of the palm, so the grasp goes on
        values = {
            "name": f"random#{len(out)}",
            "dt": dt,
            "duration": float(rng.uniform(2.5, 4.0)),
            "gravity": bool(rng.uniform() < 0.8),
            "rotation": str(rng.choice(["aim", "paper"])),
            "ground": str(rng.choice(["support", "paper"])),
            "object.radius": radius,
            "object.mass": rng.uniform(0.05, 3.0),
            "object.position": [
                rng.uniform(-0.08, 0.08) if ahead else rng.uniform(-0.2, 0.2),
                radius + float(rng.choice([0.0, 0.0, 0.03])),
                rng.uniform(0.2, 0.35) if ahead else rng.uniform(-0.3, 0.4),
            ],
            "hand.start_rotation": list(rng.uniform(-0.4, 0.4, 3)),
            "hand.finger_rate": rng.uniform(0.5, 20.0),
            "hand.aim_rate": rng.uniform(0.5, 6.0),
            "hand.lift_force": rng.uniform(1.0, 30.0),
            "ground_spring.friction": rng.uniform(0.0, 1.0),
        }
        if rng.uniform() < 0.5:
            values["hand.carry_to"] = [rng.uniform(-0.2, 0.2), 0.25, rng.uniform(0.0, 0.3)]
        if rng.uniform() < 0.5:
            values["release_at"] = rng.uniform(1.0, 3.0)
        try:
            sc = with_overrides(base, values)
            build_model(sc)  # the object may start inside the hand
        except ConfigError:
            continue
        out.append(sc)
    return out


def test_random_scenarios_agree_step_by_step():
    phases = set()
    for sc in _random_scenarios(12, seed=1):
        model = build_model(sc)
        s = initial_state(model)
        for i in range(sc.steps):
            new = step_numpy(model, s)
            _assert_same(kernel.step(model, s), new, f"{sc.name} {sc.flat()} step {i + 1}")
            s = new
            phases.add(int(s.phase[0]))
    assert phases == set(range(5)), phases  # between them, every phase was compared
