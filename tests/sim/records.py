"""For tests that call the step's functions by hand: the default scenario's ``Model.par`` record with
some fields changed, and small vectors."""

from __future__ import annotations

import numpy as np

from sim.model import build_model
from sim.scenario import load_scenario

_BASE = build_model(load_scenario("default")).par


def par(**changes):
    """The default scenario's record (dt 0.01 s, m_h 1 kg, m_o 0.5 kg, r_o 0.04 m) with ``changes``."""
    a = _BASE.copy()
    for key, value in changes.items():
        a[0][key] = value
    return a[0]


def vec(*xs):
    return np.array(xs, dtype=float)
