"""The README matches the code: the two Quick start commands, every command, every scenario key."""

import re
from pathlib import Path

from bridge.cli import build_parser
from sim.scenario import SCHEMA

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def _quick_start() -> list[str]:
    section = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```sh\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def test_quick_start_has_two_commands_and_ci_runs_the_second():
    first, second = _quick_start()
    assert first.endswith("graspbridge dry-run")
    ci = (ROOT / ".ci" / "run").read_text()
    assert second in ci.splitlines()


def test_every_command_is_documented_and_every_documented_command_exists():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    commands = set(sub.choices)
    documented = set(re.findall(r"^\| `graspbridge ([a-z-]+)`", README, re.M))
    assert commands == documented


def test_every_scenario_key_is_documented():
    table = README.split("### Scenarios", 1)[1].split("\n### ", 1)[0]
    keys = set(re.findall(r"^\| `([a-z_.]+)` \|", table, re.M))
    assert keys == set(SCHEMA)
