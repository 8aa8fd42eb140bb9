"""The suite has a per-test timeout (pytest-timeout, configured in pyproject.toml): a test that hangs
fails with its name, and the tests after it still run."""

import subprocess
import sys
import textwrap

import pytest

pytest.importorskip("pytest_timeout", reason="pytest-timeout is in the test extra: pip install -e '.[test]'")


def test_the_suite_has_a_default_timeout(request):
    assert 30 <= float(request.config.getini("timeout")) <= 300
    # the signal method fails the one test and goes on; the thread method would end the whole run
    assert request.config.getini("timeout_method") == "signal"


def test_a_test_that_sleeps_forever_fails_by_the_timeout_and_names_itself(tmp_path):
    (tmp_path / "test_hang.py").write_text(
        textwrap.dedent(
            """
            import time

            def test_sleeps_forever():
                while True:
                    time.sleep(3600)

            def test_after_the_hang():
                assert True
            """
        )
    )
    # -c points at an empty ini file so this run has its own root (no project conftest, no
    # project timeout), with the timeout method the project uses.
    (tmp_path / "pytest.ini").write_text("[pytest]\n")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-p",
            "no:cacheprovider",
            "-c",
            str(tmp_path / "pytest.ini"),
            "--rootdir",
            str(tmp_path),
            "--timeout=1",
            "--timeout-method=signal",
            "-rA",
            str(tmp_path / "test_hang.py"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    out = result.stdout + result.stderr
    assert result.returncode == 1, out
    assert "FAILED test_hang.py::test_sleeps_forever" in out, out
    assert "Timeout" in out, out
    # the suite went on past the hang
    assert "PASSED test_hang.py::test_after_the_hang" in out, out
    assert "1 failed, 1 passed" in out, out
