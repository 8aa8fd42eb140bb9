"""Errors the simulation raises for bad input (not for bugs)."""

from __future__ import annotations


class ConfigError(ValueError):
    """A scenario or geometry file, or a ``--set`` override, is wrong.

    The message is one line a user can act on: ``file:line: key: what is wrong``. Command-line tools
    print it and exit with code 2, without a traceback.
    """

    def __init__(self, message: str, *, key: str | None = None, where: str | None = None):
        self.key = key
        self.where = where
        prefix = ""
        if where:
            prefix += f"{where}: "
        if key:
            prefix += f"{key}: "
        super().__init__(prefix + message)


class MultipleConfigError(ConfigError):
    """Several problems found in one file, reported together (one per line)."""

    def __init__(self, errors: list[ConfigError]):
        self.errors = list(errors)
        ValueError.__init__(self, "\n".join(str(e) for e in self.errors))
        self.key = None
        self.where = None


class OutputError(ConfigError):
    """An output file cannot be used: a directory, a missing folder, a device, ``/proc``, an input of
    the same run, an earlier result that would be overwritten without ``--force`` -- or a write that
    failed (disk full, file too large). One line naming the path; exit code 2 before work starts."""
