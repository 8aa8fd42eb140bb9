"""CSV logs with a JSON sidecar: written row by row and flushed, read back tolerantly.

Used for the simulation's trajectory log and the bridge's drive log. ``FILE.csv`` gets a sidecar
``FILE.meta.json`` (the scenario, units, version, ...). Each row is flushed as it is written, so a run
that is killed leaves a log that parses up to its last complete row; the reader accepts a truncated
last line with a warning and rejects anything else that is malformed.

Numbers are written with ``repr`` (the shortest text that reads back to the same float), so a log
round-trips exactly.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from .errors import ConfigError


def sidecar_path(path: str | Path) -> Path:
    """``run.csv`` -> ``run.meta.json`` (any other suffix: ``name.ext.meta.json``)."""
    path = Path(path)
    stem = path.with_suffix("") if path.suffix.lower() == ".csv" else path
    return stem.with_name(stem.name + ".meta.json")


def write_json_atomic(path: str | Path, data: Mapping[str, Any]) -> None:
    """Write JSON to a temporary file beside ``path``, then rename it into place."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else repr(value))
    if value is None:
        return ""
    return str(value)


class CsvLogWriter:
    """Writes a header, then one flushed row per ``write(row)``; the sidecar is written on open and
    rewritten (with ``meta_on_close`` merged in) on close. A context manager; ``close()`` is idempotent.
    """

    def __init__(self, path: str | Path, columns: Sequence[str], meta: Mapping[str, Any]):
        self.path = Path(path)
        self.columns = list(columns)
        self.meta: dict[str, Any] = dict(meta)
        self.rows = 0
        self._file: TextIO | None = None
        if self.path.parent and not self.path.parent.exists():
            raise ConfigError("directory does not exist", where=str(self.path))
        self.meta.setdefault("columns", self.columns)
        write_json_atomic(sidecar_path(self.path), self.meta)
        file = self.path.open("w", encoding="utf-8", newline="")
        self._writer = csv.writer(file, lineterminator="\n")
        self._writer.writerow(self.columns)
        file.flush()
        self._file = file  # set last: a failed constructor leaves nothing to close

    def write(self, row: Sequence[Any]) -> None:
        if self._file is None:
            raise ValueError(f"log {self.path} is closed")
        if len(row) != len(self.columns):
            raise ValueError(f"row has {len(row)} values, header has {len(self.columns)}")
        self._writer.writerow([_cell(v) for v in row])
        self._file.flush()
        self.rows += 1

    def close(self, **meta_on_close: Any) -> None:
        if self._file is None:
            return
        file, self._file = self._file, None
        file.close()
        self.meta.update(meta_on_close)
        self.meta["rows"] = self.rows
        write_json_atomic(sidecar_path(self.path), self.meta)

    def __enter__(self) -> CsvLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class CsvLog:
    """A log read back: its columns, rows of strings, the sidecar (or {}), and warnings."""

    path: Path
    columns: list[str]
    rows: list[list[str]]
    meta: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def column(self, name: str) -> list[str]:
        i = self.columns.index(name)
        return [r[i] for r in self.rows]

    def floats(self, name: str) -> list[float]:
        """A numeric column; an empty cell is NaN. A non-number is a ConfigError with its line."""
        i = self.columns.index(name)
        out = []
        for line, r in enumerate(self.rows, start=2):
            try:
                out.append(float(r[i]) if r[i] != "" else math.nan)
            except ValueError:
                raise ConfigError(f"not a number: {r[i]!r}", key=name, where=f"{self.path}:{line}") from None
        return out


def read_csv_log(path: str | Path, required: Iterable[str] = ()) -> CsvLog:
    """Read a log written by ``CsvLogWriter``.

    A last line cut short (a killed run) is dropped with a warning; any other row with the wrong
    number of cells, or a missing required column, is a ConfigError naming file:line.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"cannot read log: {err.strerror or err}", where=str(path)) from err
    lines = text.splitlines(keepends=True)
    if not lines:
        raise ConfigError("empty log (no header)", where=str(path))
    reader = csv.reader(lines)
    columns = next(reader)
    missing = [c for c in required if c not in columns]
    if missing:
        raise ConfigError(f"missing columns: {', '.join(missing)}", where=f"{path}:1")
    rows: list[list[str]] = []
    warnings: list[str] = []
    body = list(reader)
    for n, row in enumerate(body, start=2):
        if len(row) == len(columns):
            rows.append(row)
            continue
        last = n == len(body) + 1
        if last and (len(row) < len(columns) or not text.endswith("\n")):
            warnings.append(f"{path}:{n}: last row is incomplete (the run was cut short); ignored")
            continue
        raise ConfigError(f"row has {len(row)} cells, header has {len(columns)}", where=f"{path}:{n}")
    meta: dict[str, Any] = {}
    side = sidecar_path(path)
    if side.exists():
        try:
            meta = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, ValueError) as err:
            warnings.append(f"{side}: unreadable sidecar ({err}); ignored")
    return CsvLog(path, columns, rows, meta, warnings)
