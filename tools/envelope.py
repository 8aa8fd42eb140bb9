#!/usr/bin/env python3
"""The grasp envelope: which balls are grasped and lifted, over radius x mass, for each grasp.

    tools/envelope.py [--grasp auto,power,pinch] [--radius CM,...] [--mass KG,...] [--plot FILE.png]
                      [--dt S]

Each cell is the default scenario with the ball on the ground at its radius (centre at y = r, 0.3 m
ahead), ``hand.lift_force: auto`` (the arm finds the force, at most ``hand.max_force``) and
``hand.grasp`` forced to each of ``--grasp``. A cell reads ``lifted`` (grasped and lifted, every check
passed), ``too heavy`` (held, but its weight is over max_force: it stays on the ground, as expected),
``not grasped`` or ``failed`` (a check failed: which, in brackets). Prints one markdown table per grasp;
``--plot`` draws them side by side as heat maps (needs ``graspbridge[viz]``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sim.run import simulate
from sim.scenario import load_scenario

OUTCOMES = ("lifted", "too heavy", "not grasped", "failed")


def outcome(m) -> str:
    """A cell's word for one scenario's metrics (``OUTCOMES``)."""
    if m.passed and m.lifted:
        return "lifted"
    if m.grasped and m.note and "too heavy" in m.note and m.checks["outcome_as_expected"]:
        return "too heavy"
    if not m.grasped:
        return "not grasped"
    failed = [k for k, ok in m.checks.items() if not ok]
    return "failed (" + ", ".join(failed) + ")"


def envelope(grasp: str, radii: list[float], masses: list[float], dt: float) -> list[list[str]]:
    """``[radius][mass]`` outcomes for ``hand.grasp`` = ``grasp`` (one batch)."""
    scenarios = [
        load_scenario(
            "default",
            [
                f"object.radius={r}",
                f"object.position=[0, {r}, 0.3]",
                f"object.mass={m}",
                "hand.lift_force=auto",
                f"hand.grasp={grasp}",
                f"dt={dt}",
            ],
        )
        for r in radii
        for m in masses
    ]
    words = [outcome(m) for m in simulate(scenarios).metrics]
    return [words[i * len(masses) : (i + 1) * len(masses)] for i in range(len(radii))]


def table(grasp: str, radii: list[float], masses: list[float], cells: list[list[str]]) -> str:
    head = f"| `{grasp}`: radius \\ mass | " + " | ".join(f"{m:g} kg" for m in masses) + " |"
    rule = "|---" * (len(masses) + 1) + "|"
    rows = [f"| {r * 100:g} cm | " + " | ".join(row) + " |" for r, row in zip(radii, cells, strict=True)]
    return "\n".join([head, rule, *rows])


def plot(path: str, radii, masses, results: dict[str, list[list[str]]]) -> None:
    from bridge.viz import backend

    backend.require("--plot")
    import numpy as np
    from matplotlib.colors import ListedColormap

    colours = ListedColormap(["#2e7d32", "#f9a825", "#9e9e9e", "#c62828"])
    fig = backend.figure(360 * len(results), 340)
    for k, (grasp, cells) in enumerate(results.items()):
        ax = fig.add_subplot(1, len(results), k + 1)
        code = np.array([[OUTCOMES.index(c.split(" (")[0]) for c in row] for row in cells])
        ax.imshow(code, cmap=colours, vmin=0, vmax=len(OUTCOMES) - 1, origin="lower", aspect="auto")
        ax.set_xticks(range(len(masses)), [f"{m:g}" for m in masses])
        ax.set_yticks(range(len(radii)), [f"{r * 100:g}" for r in radii])
        ax.set_xlabel("mass (kg)")
        ax.set_ylabel("radius (cm)")
        ax.set_title(f"hand.grasp: {grasp}")
    from matplotlib.patches import Patch

    handles = [Patch(color=colours(i), label=o) for i, o in enumerate(OUTCOMES)]
    fig.legend(handles=handles, loc="lower center", ncol=len(OUTCOMES), frameon=False)
    fig.subplots_adjust(bottom=0.25, wspace=0.35)
    backend.save(fig, path, what="envelope")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grasp", default="auto,power,pinch", help="grasps to sweep (default: all three)")
    ap.add_argument("--radius", default="1,1.5,2,3,5,7", help="ball radii in cm")
    ap.add_argument("--mass", default="0.01,0.1,0.5,1,2,3", help="ball masses in kg")
    ap.add_argument("--dt", type=float, default=0.01, help="time step (s)")
    ap.add_argument("--plot", metavar="FILE.png", help="also draw the tables as heat maps")
    args = ap.parse_args(argv)
    radii = [float(r) / 100 for r in args.radius.split(",")]
    masses = [float(m) for m in args.mass.split(",")]
    results = {}
    for grasp in args.grasp.split(","):
        results[grasp] = envelope(grasp, radii, masses, args.dt)
        print(table(grasp, radii, masses, results[grasp]))
        print()
    if args.plot:
        plot(args.plot, radii, masses, results)
        print(f"envelope: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
