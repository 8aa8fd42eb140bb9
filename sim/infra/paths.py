"""Where the shipped configuration files are.

`config/` at the repository root is packaged as ``graspbridge_config`` (see pyproject.toml), so it is
found the same way in a plain checkout, an editable install and a wheel.
"""

from __future__ import annotations

from pathlib import Path


def config_dir() -> Path:
    """The directory holding ``scenarios/``, ``hands/`` and ``geometry/``."""
    here = Path(__file__).resolve().parents[2] / "config"
    if (here / "scenarios").is_dir():
        return here
    from importlib.resources import files  # installed as a wheel

    return Path(str(files("graspbridge_config")))


def resolve_config(name: str | Path, subdir: str, suffix: str = ".yaml") -> Path:
    """A path as given if it exists, else a shipped file ``config/<subdir>/<name>[.yaml]``."""
    path = Path(name)
    if path.exists():
        return path
    shipped = config_dir() / subdir / path.name
    if shipped.suffix != suffix:
        shipped = shipped.with_name(shipped.name + suffix)
    return shipped if shipped.exists() else path
