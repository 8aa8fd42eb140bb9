"""Reach (issue "Grasp any size"): a ball of 1 to 7 cm radius is grasped anywhere the palm can turn to
face it -- ahead, to either side, behind, at combined X/Y offsets, on the ground or held up (gravity
off) -- and lifted: 1 cm by a pinch (``hand.grasp: auto`` chooses it), 1.5 to 7 cm by the power
grasp."""

from __future__ import annotations

import pytest

from sim.run import simulate
from sim.scenario import load_scenario

PLACES = {"ahead": (0.0, 0.3), "left": (0.3, 0.0), "right": (-0.3, 0.0), "behind": (0.0, -0.3),
          "diagonal": (0.2, 0.25), "behind_diagonal": (-0.2, -0.2)}  # fmt: skip


@pytest.mark.parametrize("radius", [0.01, 0.015, 0.02, 0.04, 0.07])
def test_a_ball_of_1_to_7_cm_is_grasped_and_lifted_wherever_the_palm_can_face_it(radius):
    scenarios, names = [], []
    for name, (x, z) in PLACES.items():
        for raised in (False, True):
            y = radius + (0.1 if raised else 0.0)
            extra = ["gravity=false"] if raised else []
            scenarios.append(
                load_scenario(
                    "default", [f"object.radius={radius}", f"object.position=[{x}, {y}, {z}]", *extra]
                )
            )
            names.append((name, raised))
    for (name, raised), m in zip(names, simulate(scenarios).metrics, strict=True):
        assert m.grasp == ("pinch" if radius < 0.015 else "power"), (name, raised)
        assert m.passed and m.grasped and m.max_penetration < 1e-3, (name, raised, m.checks)
        assert m.lifted or raised, (name, m.outcome)  # with gravity off nothing needs lifting
