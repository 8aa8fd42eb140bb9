"""tools/mutate.py (the on-demand mutation job) stays runnable: every module and test file it names
exists, its reviewed-equivalents file parses, and it needs mutmut only when it runs."""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
try:
    import mutate
finally:
    sys.path.pop(0)


def test_every_module_and_test_file_exists():
    assert mutate.MODULES
    for module, tests in mutate.MODULES.items():
        assert (ROOT / module).is_file(), module
        assert tests, module
        for t in tests:
            assert (ROOT / t).is_file(), (module, t)
    for node in mutate.DESELECT:
        assert (ROOT / node.split("::")[0]).is_file(), node


def test_the_reviewed_equivalents_parse_and_name_configured_modules():
    entries = mutate._equivalents()
    assert entries
    for (module, line), why in entries.items():
        assert module in mutate.MODULES, module
        assert line and why, (module, line)
        if line.startswith("re:"):
            re.compile(line[3:])


def test_an_equivalent_whose_code_holds_the_separator_parses_whole(tmp_path, monkeypatch):
    f = tmp_path / "eq.txt"
    f.write_text(
        "# a comment\nbridge/jointmap.py | bad = (x <= lo) | (x > hi) | a goal on a limit: the same\n"
    )
    monkeypatch.setattr(mutate, "EQUIVALENTS", f)
    assert mutate._equivalents() == {
        ("bridge/jointmap.py", "bad = (x <= lo) | (x > hi)"): "a goal on a limit: the same"
    }


def test_list_runs_without_mutmut():
    out = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "mutate.py"), "--list"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "bridge/jointmap.py: tests/bridge/test_jointmap.py" in out


def test_the_scratch_directory_is_git_ignored():
    assert "/.mutation/" in (ROOT / ".gitignore").read_text().splitlines()


def test_unjit_comments_out_the_jit_decorators_and_keeps_the_lines(tmp_path):
    src = tmp_path / "m.py"
    src.write_text(
        "@jit\ndef f(x):\n    return x\n\n\n@jit(inline=True)\ndef g(x):\n    return x\n\n"
        "def h(jit):\n    return jit\n",
        encoding="utf-8",
    )
    before = src.read_text(encoding="utf-8").splitlines()
    assert mutate._unjit(src) == 2
    after = src.read_text(encoding="utf-8").splitlines()
    assert len(after) == len(before)  # file:line of every survivor stays right
    assert after[0].startswith("# @jit") and after[5].startswith("# @jit(inline=True)")
    assert [a for a, b in zip(after, before, strict=True) if a != b] == [after[0], after[5]]
    namespace = {}
    exec(compile(src.read_text(encoding="utf-8"), str(src), "exec"), namespace)  # plain functions now
    assert namespace["g"](3) == 3 and namespace["h"](4) == 4
