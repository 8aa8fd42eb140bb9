"""``graspbridge sweep``: a grid of scenarios run as one batch; a CSV of metrics and a pass rate."""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import sys
from typing import Any

import yaml

from . import _shared

NAME = "sweep"
HELP = "Run a grid of scenario parameters as one batch and write a CSV of metrics per scenario."


def configure(p: argparse.ArgumentParser) -> None:
    _shared.add_scenario(p)
    p.add_argument(
        "--grid",
        metavar="KEY=V1,V2,...",
        action="append",
        default=[],
        help="a parameter and its values, e.g. --grid object.radius=0.02,0.03,0.05 "
        "(repeatable; the sweep is the product of all grids)",
    )
    p.add_argument(
        "--out",
        metavar="FILE.csv",
        default="sweep.csv",
        help="where to write one row per scenario (default: sweep.csv)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")


def split_values(text: str) -> list[str]:
    """Split on commas that are not inside brackets: ``[0,1,2],[3,4,5]`` -> two values."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.strip() for p in parts if p.strip()]


def parse_grid(items: list[str]) -> list[tuple[str, list[Any]]]:
    from sim.infra.errors import ConfigError

    grid = []
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip() or not raw.strip():
            raise ConfigError(f"expected KEY=V1,V2,..., got {item!r}", where="--grid")
        try:
            values = [yaml.safe_load(v) for v in split_values(raw)]
        except yaml.YAMLError as err:
            raise ConfigError(f"cannot parse values {raw!r}", key=key.strip(), where="--grid") from err
        grid.append((key.strip(), values))
    return grid


def run(args: argparse.Namespace) -> int:
    from sim.infra.errors import ConfigError
    from sim.infra.memory import keep_freed_memory
    from sim.run import simulate
    from sim.scenario import load_scenario, with_overrides

    base = load_scenario(args.scenario, args.overrides)
    grid = parse_grid(args.grid)
    keys = [k for k, _ in grid]
    combos = list(itertools.product(*(v for _, v in grid))) if grid else [()]
    scenarios, invalid = [], {}
    for i, combo in enumerate(combos):
        values = dict(zip(keys, combo, strict=True))
        values["name"] = f"{base.name}#{i}"
        try:
            scenarios.append((i, with_overrides(base, values, where="--grid")))
        except ConfigError as err:  # one bad combination does not sink the sweep
            invalid[i] = str(err).replace("\n", "; ")
    if not scenarios:
        raise ConfigError(
            f"every combination is invalid; first: {next(iter(invalid.values()))}", where="--grid"
        )
    from bridge.progress import Progress

    steps = max(sc.steps for _, sc in scenarios)
    progress = Progress(f"sweep of {len(scenarios)} scenarios", unit="step")
    done = [0]

    def on_chunk(model, rows) -> None:
        done[0] += len(rows.t)
        progress.update(done[0], steps, "")

    _shared.prepare_simulation()
    keep_freed_memory()  # a big batch allocates large arrays every step: reuse them (process-wide)
    result = simulate([sc for _, sc in scenarios], on_chunk=on_chunk if progress.enabled else None)
    progress.done()
    by_index = dict(zip((i for i, _ in scenarios), result.metrics, strict=True))
    rows = []
    for i, combo in enumerate(combos):
        row: dict[str, Any] = dict(zip(keys, combo, strict=True))
        if i in by_index:
            row.update(by_index[i].as_dict())
            row["error"] = ""
        else:
            row.update(scenario=f"{base.name}#{i}", passed=False, error=invalid[i])
        rows.append(row)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    with open(args.out, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({k: _cell(v) for k, v in row.items()})
    passed = sum(1 for m in result.metrics if m.passed)
    summary = {
        "scenarios": len(rows),
        "passed": passed,
        "invalid": len(invalid),
        "pass_rate": passed / len(rows),
        "out": args.out,
    }
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        for i, why in invalid.items():
            print(f"scenario #{i} not run: {why}")
        print(f"{passed}/{len(rows)} scenarios pass ({100.0 * passed / len(rows):.0f}%); wrote {args.out}")
    return 0


def _cell(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return ";".join(str(x) for x in v)
    if isinstance(v, bool):
        return int(v)
    return v
