"""The running step against golden trajectories (``tests/sim/golden``, written by
``tools/make_golden.py``): every field of every kept state, and the metrics, of the shipped scenarios,
the switches they leave at their defaults and random scenarios over the whole parameter space.

A golden file changes only with an intended change of the physics: rerun the tool, look at what
moved (it prints the metrics that changed), and commit the files with the change that explains them.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.model import build_model
from sim.run import simulate
from sim.state import State, initial_state
from sim.step import step

sys.path.insert(0, str(Path(__file__).resolve().parent / "golden"))
from golden_cases import EVERY, HERE, cases

CASES = cases()
EXACT = {"phase", "collided", "inst", "ground_on"}


@pytest.mark.parametrize("sc", CASES, ids=[sc.name for sc in CASES])
def test_every_kept_state_matches_the_golden_trajectory(sc):
    golden = np.load(HERE / f"{sc.name}.npz")
    kept = list(golden["step"])
    assert kept[-1] == sc.steps and kept[1] - kept[0] == EVERY
    model = build_model(sc)
    s = initial_state(model)
    row = 0
    for k in range(sc.steps + 1):
        if k == kept[row]:
            for name in State._fields:
                got, want = np.asarray(getattr(s, name)[0]), golden[name][row]
                where = f"{sc.name} step {k}: {name}"
                if name in EXACT:
                    assert np.array_equal(got, want), where
                else:
                    np.testing.assert_allclose(
                        got, want, rtol=1e-9, atol=1e-12, equal_nan=True, err_msg=where
                    )
            row += 1
        if k < sc.steps:
            s = step(model, s)


def test_the_whole_batch_reproduces_every_golden_metric():
    for sc, m in zip(CASES, simulate(CASES).metrics, strict=True):
        want = json.loads((HERE / f"{sc.name}.metrics.json").read_text())
        got = m.as_dict()
        for key, value in want.items():
            if isinstance(value, float) and isinstance(got[key], float):
                assert abs(got[key] - value) <= 1e-9 * max(1.0, abs(value)), (sc.name, key)
            else:
                assert got[key] == value, (sc.name, key)


def test_between_them_the_cases_reach_every_phase():
    phases = set()
    for sc in CASES:
        phases.update(np.load(HERE / f"{sc.name}.npz")["phase"].tolist())
    assert phases == {0, 1, 2, 3, 4}
