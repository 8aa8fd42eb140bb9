"""Helpers for the tests that run a graspbridge command as a separate process."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest


def wait_for_rows(log: Path, rows: int, proc: subprocess.Popen, timeout: float = 30.0) -> None:
    """Until the log has ``rows`` data rows (the run is under way); fails if the process ends first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and log.read_text().count("\n") > rows:
            return
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the run ended early ({proc.returncode}): {out}\n{err}")
        time.sleep(0.02)
    proc.kill()
    pytest.fail("the run did not get under way")
