"""Write the golden trajectories that ``tests/sim/test_golden.py`` compares the step with.

    python tools/make_golden.py            # rewrite tests/sim/golden/*.npz and *.metrics.json

Run it only for an intended change of the physics; it prints, per case, the metrics that moved against
the files it replaces, so the commit can say what the change did.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "sim" / "golden"))

from golden_cases import EVERY, HERE, cases  # noqa: E402

from sim.model import build_model  # noqa: E402
from sim.run import simulate  # noqa: E402
from sim.state import State, initial_state  # noqa: E402
from sim.step import step  # noqa: E402


def main() -> int:
    for sc in cases():
        model = build_model(sc)
        s = initial_state(model)
        kept: dict[str, list] = {name: [] for name in State._fields}
        rows = []
        for k in range(sc.steps + 1):
            if k % EVERY == 0 or k == sc.steps:
                rows.append(k)
                for name in State._fields:
                    kept[name].append(np.array(getattr(s, name)[0]))
            if k < sc.steps:
                s = step(model, s)
        metrics = simulate(sc).metrics[0].as_dict()
        meta = HERE / f"{sc.name}.metrics.json"
        old = json.loads(meta.read_text()) if meta.exists() else {}
        moved = [k for k, v in metrics.items() if old.get(k) != v]
        np.savez_compressed(
            HERE / f"{sc.name}.npz", step=np.array(rows), **{k: np.stack(v) for k, v in kept.items()}
        )
        meta.write_text(json.dumps(metrics, indent=1) + "\n")
        print(
            f"{sc.name}: {sc.steps} steps, passed {metrics['passed']}; moved: {', '.join(moved) or 'nothing'}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
