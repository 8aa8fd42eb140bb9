#!/usr/bin/env python3
"""Mutation testing of the safety path, on demand (never in CI): does the suite notice a one-line bug?

    tools/mutate.py                          # every module of the safety path, one after another
    tools/mutate.py bridge/jointmap.py       # one module, with only its tests (a few minutes)
    tools/mutate.py --list                   # the modules and the tests each one runs
    tools/mutate.py bridge/drive.py --keep   # ... then, after adding tests for its survivors:
    tools/mutate.py bridge/drive.py --again  # re-runs only the mutants the new tests reach

It runs mutmut 3 (``pip install -e '.[mutation]'``) on a private copy of the repository, never on the
working tree: the committed tree (``HEAD``; ``--worktree`` for the files as they are now, tracked and
untracked) is copied to ``.mutation/<module>/`` (git-ignored), and mutmut works in a ``mutants/``
directory inside that copy. Other people's test runs in the working tree never see a mutated file.

For each module it prints the score -- killed / (mutants - reviewed equivalents), where a timeout
counts as killed and "no tests" (no selected test reaches the mutated function) as not killed; the
raw killed / mutants beside it -- and every mutant that was not killed, as ``file:line``, its status
(or why it is a reviewed equivalent, from ``tools/mutate_equivalents.txt``) and the diff.
``--json FILE`` writes the same as JSON; ``--report`` re-reads a run kept with ``--keep``.

Why mutmut 3 and not cosmic-ray: mutmut works in a ``mutants/`` copy and switches mutants at run time
(one trampolined copy, a forked worker per mutant), so no file is ever mutated in place and a mutant
costs only the tests that reach its function; cosmic-ray rewrites the file in place and starts a
fresh test process per mutant (numpy and the SDKs re-imported each time), several times slower here.

Settings, and why:
- ``MODULES`` maps each module to the tests that exercise it, so a run is quick; mutmut then runs, for
  each mutant, only the selected tests that reach the mutated function.
- ``string.lower``/``string.upper`` mutants are off: they only re-case a literal that the
  ``string.wrap`` mutant (``"x"`` -> ``"XXxXX"``) already changes, so they add no power, only runs.
- A mutant's CPU-time limit is ``4 x (its tests' time + 5 s)`` (mutmut's default is 30 x): a mutant
  that makes the code loop forever counts as killed (timeout) within a minute or two, not ten.
- ``--max-children`` defaults to 1 (the machine is shared); ``PYTHONPATH`` points subprocesses that a
  test starts (``python -m bridge ...``) at the mutated copy too, so those tests can kill mutants.

- ``sim/`` modules run under ``NUMBA_DISABLE_JIT=1`` (plain Python: no 15 s compile per mutant), with
  their ``@jit`` lines commented out in the copy, since mutmut 3 does not mutate decorated functions
  (``_unjit``; under that setting ``jit`` is the identity, so the code tested is the same).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRATCH = ROOT / ".mutation"

_GUARD_TESTS = ("tests/bridge/test_guard.py", "tests/bridge/test_safety_mutants.py")
_BUS_TESTS = (
    "tests/bridge/test_bus_contract.py",
    "tests/bridge/test_bus_mock.py",
    "tests/bridge/test_bus_registry.py",
    "tests/bridge/test_bus_sdk.py",
    "tests/bridge/test_bus_emulated.py",
    "tests/bridge/test_safety_mutants.py",
    "tests/bridge/test_bus_mutants.py",
    "tests/bridge/test_backend_mutants.py",
    "tests/bridge/test_sdkbus_mutants.py",
    "tests/bridge/test_present_block.py",
    "tests/bridge/test_bus_read_mutants.py",
)
# In-process tests only: the emulator-over-pty tests (tests/integration/) cost 15 s a mutant and the
# subprocess ones cannot be selected per mutant; tests/bridge/test_drive_mutants.py covers their paths.
_DRIVE_TESTS = (
    "tests/bridge/test_drive.py",
    "tests/bridge/test_drive_mutants.py",
    "tests/bridge/test_drive_read_mutants.py",
    "tests/bridge/test_safety_mutants.py",
)

# The step's hand-computed tests and the scenario runs that check the same physics end to end.
_SIM_TESTS = (
    "tests/sim/test_physics_by_hand.py",
    "tests/sim/test_sim_step.py",
    "tests/sim/test_sim_forces.py",
)

# module -> the test files that exercise it (paths from the repository root)
MODULES: dict[str, tuple[str, ...]] = {
    "bridge/jointmap.py": (
        "tests/bridge/test_jointmap.py",
        "tests/bridge/test_jointmap_mutants.py",
        "tests/bridge/test_extra_servos.py",
        "tests/bridge/test_drive.py",
        "tests/bridge/test_safety_mutants.py",
    ),
    "bridge/buses/base.py": _BUS_TESTS,
    "bridge/buses/mock.py": (*_BUS_TESTS, "tests/bridge/test_drive.py"),
    "bridge/buses/sdkbus.py": _BUS_TESTS,
    # the present and health blocks: where a reading lies in the bytes of one read, and its decoding
    "bridge/buses/present.py": (*_BUS_TESTS, "tests/bridge/test_drive_mutants.py"),
    # the models' registers and value encoding: every goal and reading goes through them
    "bridge/servo_models.py": (
        *_BUS_TESTS,
        "tests/bridge/test_servo_models_mutants.py",
        "tests/bridge/test_model_data.py",
        "tests/bridge/test_handfile_models.py",
        "tests/emulator/test_wire_sizes.py",
    ),
    "bridge/buses/health.py": (*_BUS_TESTS, "tests/bridge/test_drive_mutants.py"),
    "bridge/buses/dynamixel.py": _BUS_TESTS,
    "bridge/buses/feetech.py": _BUS_TESTS,
    "bridge/drive.py": _DRIVE_TESTS,
    "bridge/guard.py": (*_GUARD_TESTS, "tests/bridge/test_drive.py"),
    # closing on contact by load, and servo health: part of the drive loop's safety path
    "bridge/holds.py": ("tests/bridge/test_holds.py", "tests/bridge/test_drive_mutants.py"),
    "bridge/health.py": ("tests/bridge/test_handfile_health.py",),
    "bridge/handfile.py": (
        "tests/bridge/test_handfile.py",
        "tests/bridge/test_handfile_sim.py",
        "tests/bridge/test_jointmap.py",
        "tests/bridge/test_safety_mutants.py",
        "tests/bridge/test_handfile_mutants.py",
        # the sections validated since: health, servo models and setup, follow and hold servos
        "tests/bridge/test_handfile_health.py",
        "tests/bridge/test_handfile_models.py",
        "tests/bridge/test_extra_servos.py",
    ),
    "bridge/calibration.py": ("tests/bridge/test_calibration.py", "tests/bridge/test_calibration_mutants.py"),
    # the step's physics: force transfer, contact, integration (run as plain Python, see _SIM_ENV)
    "sim/forces.py": _SIM_TESTS,
    "sim/contact.py": _SIM_TESTS,
    "sim/integrate.py": _SIM_TESTS,
}

DISABLED_MUTATION_TYPES = ("string.lower", "string.upper")
# Tests left out of mutation runs: random faults on a real-time emulator thread. Under mutmut's
# tracing the emulator thread is starved, answers later than any settle time, and a late reply is
# then read as the next request's answer -- the test fails on the unmutated code.
DESELECT = (
    "tests/bridge/test_bus_emulated.py::test_a_lossy_link_never_passes_a_stale_value_as_fresh",
    "tests/bridge/test_bus_emulated.py::test_late_replies_are_not_taken_for_another_register",
)
# The simulation's physics is numba-compiled (``sim.infra.jit.jit``). mutmut 3 leaves decorated
# functions alone, and a compiled mutant would cost a 15 s compile each; so for a ``sim/`` module the
# run sets NUMBA_DISABLE_JIT=1, under which ``jit`` returns the very function it was given (plain
# Python), and the module's ``@jit`` lines are turned into comments in the private copy only (the
# same identity, written out; line numbers are kept). The working tree is never touched.
_SIM_ENV = {"NUMBA_DISABLE_JIT": "1"}
_JIT_LINE = re.compile(r"^(\s*)(@jit(\(.*\))?\s*)$", re.MULTILINE)


def _unjit(path: Path) -> int:
    """Comment out the ``@jit`` decorators of one module (in the mutation copy); returns how many."""
    text = path.read_text(encoding="utf-8")
    new, n = _JIT_LINE.subn(r"\1# \2  (identity under NUMBA_DISABLE_JIT=1: tools/mutate.py)", text)
    path.write_text(new, encoding="utf-8")
    return n


# Survivors reviewed as equivalent (they cannot change behaviour), one a line:
#   module | the mutated line, as `mutmut show` prints it after "+" (or re:REGEX) | why
EQUIVALENTS = Path(__file__).with_name("mutate_equivalents.txt")


def _equivalents() -> dict[tuple[str, str], str]:
    out = {}
    if EQUIVALENTS.exists():
        for raw in EQUIVALENTS.read_text(encoding="utf-8").splitlines():
            if raw.strip() and not raw.startswith("#"):
                # the code may hold " | " itself: the module is before the first, the why after the last
                module, rest = raw.split(" | ", 1)
                line, why = rest.rsplit(" | ", 1)
                out[(module.strip(), line.strip())] = why.strip()
    return out


# A test run that a mutant interrupted (exit 2: an unhandled Ctrl-C reached pytest) or that died of a
# signal the mutant left unhandled ("suspicious": no exit code) was broken by the mutant: killed.
KILLED = {
    "killed",
    "timeout",
    "segfault",
    "caught by type check",
    "check was interrupted by user",
    "suspicious",
}


def _copy_tree(dest: Path, *, worktree: bool) -> None:
    """The repository's files into ``dest``: the committed tree, or the working tree's files."""
    dest.mkdir(parents=True)
    if worktree:
        files = subprocess.run(
            ["git", "ls-files", "-z", "-co", "--exclude-standard"],
            cwd=ROOT,
            check=True,
            capture_output=True,
        ).stdout.split(b"\0")
        for name in filter(None, (f.decode() for f in files)):
            src = ROOT / name
            if src.is_file():
                (dest / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / name)
        return
    with tempfile.TemporaryFile() as archive:
        subprocess.run(["git", "archive", "--format=tar", "HEAD"], cwd=ROOT, check=True, stdout=archive)
        archive.seek(0)
        with tarfile.open(fileobj=archive) as tar:
            safe = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}
            tar.extractall(dest, **safe)


def _toml_list(items) -> str:
    return "[" + ", ".join(json.dumps(str(i)) for i in items) + "]"


def _configure(copy: Path, module: str, tests: tuple[str, ...]) -> None:
    """Append mutmut's settings for this one module to the copy's pyproject.toml."""
    source_root = module.split("/", 1)[0]  # "bridge" or "sim": the package mutmut copies
    also_copy = sorted({"bridge", "sim", "config", "tools"} - {source_root})
    config = f"""
[tool.mutmut]
source_paths = {_toml_list([source_root])}
only_mutate = {_toml_list([module])}
also_copy = {_toml_list(also_copy)}
pytest_add_cli_args_test_selection = {_toml_list(tests)}
pytest_add_cli_args = {_toml_list(["-p", "no:cacheprovider", *(f"--deselect={t}" for t in DESELECT)])}
disable_mutation_types = {_toml_list(DISABLED_MUTATION_TYPES)}
use_git_change_detection = false
timeout_multiplier = 2.0
timeout_constant = 5.0
"""
    with open(copy / "pyproject.toml", "a", encoding="utf-8") as f:
        f.write(config)


def _results(copy: Path, module: str) -> dict:
    """Read mutmut's verdicts for ``module`` from the copy: score, and every mutant not killed."""
    from mutmut.stats import status_by_exit_code

    meta = json.loads((copy / "mutants" / (module + ".meta")).read_text(encoding="utf-8"))
    source = (copy / module).read_text(encoding="utf-8").splitlines()
    counts: dict[str, int] = {}
    survivors = []
    alive = sum(
        1 for c in meta["exit_code_by_key"].values() if status_by_exit_code[c] not in (*KILLED, "skipped")
    )
    if alive:  # one ``mutmut show`` each, a few seconds apiece: say so, or a long wait looks like a hang
        print(
            f"mutate.py: {module}: reading the diffs of the {alive} mutants not killed",
            file=sys.stderr,
            flush=True,
        )
    for name, code in sorted(meta["exit_code_by_key"].items()):
        status = status_by_exit_code[code]
        counts[status] = counts.get(status, 0) + 1
        if status in KILLED or status == "skipped":
            continue
        span = meta.get("source_span_by_key", {}).get(name)
        line = span[0] if span else None
        survivors.append(
            {
                "mutant": name,
                "status": status,
                "where": f"{module}:{line}" if line else module,
                "line": line,
                "source": source[line - 1].strip() if line else "",
                "diff": _diff(copy, name),
            }
        )
    killed = sum(n for s, n in counts.items() if s in KILLED)
    total = sum(n for s, n in counts.items() if s != "skipped")
    reviewed = _equivalents()
    patterns = [
        (re.compile(line[3:]), why)
        for (m, line), why in reviewed.items()
        if m == module and line[:3] == "re:"
    ]
    for s in survivors:
        added = [line[1:].strip() for line in s["diff"].splitlines() if line.startswith("+")]
        s["equivalent"] = next((reviewed[(module, a)] for a in added if (module, a) in reviewed), None)
        if s["equivalent"] is None:  # "re:" entries: one reason for a family of identical mutants
            s["equivalent"] = next((why for a in added for p, why in patterns if p.search(a)), None)
    equivalent = sum(1 for s in survivors if s["equivalent"])
    survivors.sort(key=lambda s: (s["line"] or 0, s["mutant"]))
    return {
        "module": module,
        "mutants": total,
        "killed": killed,
        "equivalent": equivalent,
        "raw_score": killed / total if total else 1.0,
        "score": killed / (total - equivalent) if total > equivalent else 1.0,
        "counts": counts,
        "survivors": survivors,
    }


def _diff(copy: Path, name: str) -> str:
    """The changed lines of one mutant (``-`` original, ``+`` mutant), from ``mutmut show``."""
    out = subprocess.run([_mutmut(), "show", name], cwd=copy, capture_output=True, text=True).stdout
    lines = [line for line in out.splitlines() if line[:1] in "+-" and not line.startswith(("+++", "---"))]
    return "\n".join(line.rstrip() for line in lines)


def _mutmut() -> str:
    """mutmut's own command (``python -m mutmut`` re-imports its main module: mutmut warns against it)."""
    exe = shutil.which("mutmut", path=str(Path(sys.executable).parent)) or shutil.which("mutmut")
    if exe is None:
        raise SystemExit("mutmut is not installed: pip install -e '.[mutation]'")
    return exe


def _foreground_signals() -> None:
    """In mutmut's process: signals as in a foreground shell (none ignored), so the guard's signal
    tests mean the same when this tool runs as a background job or under nohup (which ignore SIGINT
    or SIGHUP, and the guard leaves an ignored signal alone)."""
    for sig in signal.valid_signals():
        try:
            if signal.getsignal(sig) == signal.SIG_IGN:
                signal.signal(sig, signal.SIG_DFL)
        except (OSError, ValueError):  # SIGKILL, SIGSTOP and the like
            pass


def _scratch(module: str) -> Path:
    return SCRATCH / module.replace("/", "_").removesuffix(".py")


def _refresh_tests(copy: Path, *, worktree: bool) -> None:
    """Replace the kept copy's ``tests/`` and ``pyproject.toml`` by today's (``--again``); the module
    under test and its mutants stay as they were."""
    fresh = copy.with_name(copy.name + ".fresh")
    shutil.rmtree(fresh, ignore_errors=True)
    _copy_tree(fresh, worktree=worktree)
    shutil.rmtree(copy / "tests")
    shutil.move(fresh / "tests", copy / "tests")
    shutil.copy2(fresh / "pyproject.toml", copy / "pyproject.toml")
    shutil.rmtree(fresh)


def run_module(
    module: str, *, max_children: int, worktree: bool, keep: bool, log, again: bool = False
) -> dict:
    tests = MODULES[module]
    copy = _scratch(module)
    sim = module.startswith("sim/")
    if again and (copy / "mutants" / (module + ".meta")).exists():
        # mutmut re-collects the tests that changed and re-runs the mutants of the functions they reach
        _refresh_tests(copy, worktree=worktree)
        _configure(copy, module, tests)
    else:
        if copy.exists():
            shutil.rmtree(copy)
        _copy_tree(copy, worktree=worktree)
        _configure(copy, module, tests)
        if sim:
            _unjit(copy / module)
        # made before mutmut starts: a PYTHONPATH entry that does not exist at start-up is skipped for
        # good by the import system, and the tests would then import the working tree's modules
        (copy / "mutants").mkdir()
    env = dict(os.environ)
    # subprocesses a test starts import the mutated copy too (mutmut sets MUTANT_UNDER_TEST for them)
    env["PYTHONPATH"] = os.pathsep.join([str(copy / "mutants"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.pop("GRASPBRIDGE_HW_PORT", None)  # never on hardware
    if sim:
        env.update(_SIM_ENV)
    with open(copy / "mutmut.log", "w", encoding="utf-8") as out:
        proc = subprocess.run(
            [_mutmut(), "run", "--max-children", str(max_children)],
            cwd=copy,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
            preexec_fn=_foreground_signals,
        )
    if proc.returncode != 0 or not (copy / "mutants" / (module + ".meta")).exists():
        tail = (copy / "mutmut.log").read_text(encoding="utf-8", errors="replace")[-3000:]
        raise SystemExit(f"mutmut failed on {module} (exit {proc.returncode}); the end of its log:\n{tail}")
    result = _results(copy, module)
    _print(result, log)
    if not keep:
        shutil.rmtree(copy, ignore_errors=True)
    return result


def _print(result: dict, log) -> None:
    c = result["counts"]
    detail = ", ".join(f"{n} {s}" for s, n in sorted(c.items()))
    print(
        f"\n== {result['module']}: {result['score']:.1%} without the {result['equivalent']} reviewed "
        f"equivalents, {result['raw_score']:.1%} raw ({result['killed']} of {result['mutants']} killed; "
        f"{detail})",
        file=log,
    )
    for s in sorted(result["survivors"], key=lambda s: s["equivalent"] is not None):
        status = f"equivalent ({s['equivalent']})" if s["equivalent"] else s["status"]
        print(f"{s['where']}: {status}: {s['mutant']}", file=log)
        for line in s["diff"].splitlines():
            print(f"    {line}", file=log)
    log.flush()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0])
    parser.add_argument("modules", nargs="*", help="modules to mutate (default: all of MODULES)")
    parser.add_argument("--list", action="store_true", help="list the modules and their tests, and stop")
    parser.add_argument("--max-children", type=int, default=1, help="parallel mutants (default 1)")
    parser.add_argument("--worktree", action="store_true", help="copy the working tree, not HEAD")
    parser.add_argument("--keep", action="store_true", help="keep .mutation/<module>/ for mutmut browse")
    parser.add_argument("--json", type=Path, help="also write the results to this JSON file")
    parser.add_argument("--report", action="store_true", help="only re-read the runs kept by --keep")
    parser.add_argument(
        "--again",
        action="store_true",
        help="re-run a kept run with today's tests: only the mutants changed tests reach (implies --keep)",
    )
    args = parser.parse_args(argv)

    if args.list:
        for module, tests in MODULES.items():
            print(f"{module}: {' '.join(tests)}")
        return 0
    unknown = [m for m in args.modules if m not in MODULES]
    if unknown:
        parser.error(f"not a configured module: {', '.join(unknown)} (choose from {', '.join(MODULES)})")
    try:
        import mutmut  # noqa: F401
    except ImportError:
        parser.error("mutmut is not installed: pip install -e '.[mutation]'")

    results = []
    for module in args.modules or list(MODULES):
        if args.report:
            results.append(_results(_scratch(module), module))
            _print(results[-1], sys.stdout)
            continue
        results.append(
            run_module(
                module,
                max_children=args.max_children,
                worktree=args.worktree,
                keep=args.keep or args.again,
                log=sys.stdout,
                again=args.again,
            )
        )
    killed = sum(r["killed"] for r in results)
    total = sum(r["mutants"] for r in results)
    equivalent = sum(r["equivalent"] for r in results)
    score = killed / (total - equivalent) if total > equivalent else 1.0
    print(
        f"\n== overall: {score:.1%} without the {equivalent} reviewed equivalents "
        f"({killed} of {total} killed, {killed / total if total else 1:.1%} raw)"
    )
    for r in results:
        print(
            f"   {r['module']}: {r['score']:.1%} ({r['killed']}/{r['mutants']} killed, "
            f"{r['equivalent']} equivalent, {r['raw_score']:.1%} raw)"
        )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
