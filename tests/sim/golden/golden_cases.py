"""The scenarios whose trajectories are kept as golden files (``tools/make_golden.py`` writes them,
``tests/sim/test_golden.py`` compares the running code with them, field by field).

The shipped scenarios, the switches they leave at their defaults, and random variations over the
whole parameter space (a fixed seed, so the same every run).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim.infra.errors import ConfigError
from sim.infra.paths import config_dir
from sim.model import build_model
from sim.scenario import Scenario, load_scenario, with_overrides

HERE = Path(__file__).resolve().parent
EVERY = 4  # a golden file keeps every 4th state (and the last)


def _random(n: int, seed: int) -> list[Scenario]:
    rng = np.random.default_rng(seed)
    base = load_scenario("default")
    out: list[Scenario] = []
    while len(out) < n:
        radius = rng.uniform(0.012, 0.06)
        dt = float(rng.choice([0.005, 0.01, 0.02]))
        ahead = rng.uniform() < 0.8  # mostly in reach ahead of the palm, so the grasp goes on
        values = {
            "name": f"random{len(out)}",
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


def cases() -> list[Scenario]:
    """Every golden scenario, each with a unique name (the golden file's stem)."""
    base = load_scenario("default")
    shipped = [load_scenario(p.stem) for p in sorted((config_dir() / "scenarios").glob("*.yaml"))]
    extra = [
        with_overrides(
            base, {"name": "paper_rotation", "rotation": "paper", "object.position": [0.06, 0.04, 0.3]}
        ),
        with_overrides(base, {"name": "paper_ground", "ground": "paper"}),
        with_overrides(base, {"name": "carry", "hand.carry_to": [0.1, 0.3, 0.1]}),
        with_overrides(base, {"name": "behind", "object.position": [0.0, 0.04, -0.3]}),
        with_overrides(base, {"name": "frictionless", "ground_spring.friction": 0.0, "object.mass": 2.0}),
    ]
    return shipped + extra + _random(6, seed=1)
