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
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from .errors import ConfigError, OutputError
from .paths import check_output, open_output, write_text_atomic


def sidecar_path(path: str | Path) -> Path:
    """``run.csv`` -> ``run.meta.json`` (any other suffix: ``name.ext.meta.json``)."""
    path = Path(path)
    stem = path.with_suffix("") if path.suffix.lower() == ".csv" else path
    return stem.with_name(stem.name + ".meta.json")


def write_json_atomic(path: str | Path, data: Mapping[str, Any], *, what: str = "sidecar") -> None:
    """Write JSON to a temporary file beside ``path``, then rename it into place (``OutputError`` if
    it cannot be written)."""
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n", what=what)


def cell_text(value: Any) -> str:
    """A value as a log cell: floats by ``repr`` (exact), booleans as 1/0, None as empty."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else repr(value))
    if value is None:
        return ""
    return str(value)


class CsvLogWriter:
    """Writes a header, then one flushed row per ``write(row)``; the sidecar is written when the file
    is created and rewritten (with ``meta_on_close`` merged in) on close. A context manager;
    ``close()`` is idempotent.

    The path is checked when the writer is made (``sim.infra.paths.check_output``: no directory,
    device, missing folder, input of the run -- ``inputs`` -- or, without ``force``, existing file or
    sidecar), so a bad path fails before any work. With ``lazy`` the file and its sidecar are created
    only by the first ``write`` (a run that never started leaves nothing behind); ``unique`` takes the
    next free name (``run-2.csv``, ``run-3.csv`` ...) if another run created the file in the meantime
    (for default names). A failed write (disk full, file too large) raises ``OutputError``, naming the
    rows already on disk, which stay readable.
    """

    def __init__(
        self,
        path: str | Path,
        columns: Sequence[str],
        meta: Mapping[str, Any],
        *,
        force: bool = False,
        inputs: Iterable[str | Path] = (),
        lazy: bool = False,
        unique: bool = False,
        what: str = "log",
    ):
        self.path = Path(path)
        self.columns = list(columns)
        self.meta: dict[str, Any] = dict(meta)
        self.meta.setdefault("columns", self.columns)
        self.rows = 0
        self.what = what
        self.force = force
        self.unique = unique
        self.failed: OutputError | None = None
        self._file: TextIO | None = None
        self._closed = False
        self._made = False
        if not unique:
            check_output(
                self.path, what=what, force=force, inputs=inputs, companions=[sidecar_path(self.path)]
            )
        if not lazy:
            self._create()

    @property
    def created(self) -> bool:
        """Whether the file exists yet (a lazy writer creates it on its first row)."""
        return self._made

    def _create(self) -> None:
        stem, n = self.path, 1
        while True:
            try:
                if self.unique:
                    self.path.parent.mkdir(parents=True, exist_ok=True)
                    if sidecar_path(self.path).exists():
                        raise FileExistsError(self.path)
                file = self._open()
                break
            except FileExistsError:
                if not self.unique or n >= 1000:
                    raise OutputError(
                        f"the {self.what} already exists: pass --force to overwrite it, or choose another "
                        "path",
                        where=str(self.path),
                    ) from None
                n += 1
                self.path = stem.with_name(f"{stem.stem}-{n}{stem.suffix}")
            except OSError as err:
                raise OutputError(
                    f"cannot create the {self.what}: {err.strerror or err}", where=str(self.path)
                ) from None
        try:
            write_json_atomic(sidecar_path(self.path), self.meta, what=f"{self.what} sidecar")
            self._writer = csv.writer(file, lineterminator="\n")
            self._writer.writerow(self.columns)
            file.flush()
        except BaseException as err:
            try:
                file.close()
            except OSError:
                pass
            if isinstance(err, OSError):
                raise self._failure(err) from None
            raise
        self._file = file  # set last: a failed creation leaves nothing to close
        self._made = True

    def _open(self) -> TextIO:
        """The new file, for text (a subclass may wrap another stream: ``bridge.formats.gzlog``)."""
        return open_output(self.path, force=self.force, what=self.what)  # type: ignore[return-value]

    def _failure(self, err: OSError) -> OutputError:
        kept = f"the {self.rows} rows written before it are kept" if self.rows else "no row was written"
        self.failed = OutputError(
            f"cannot write the {self.what}: {err.strerror or err} ({kept})", where=str(self.path)
        )
        return self.failed

    def write(self, row: Sequence[Any]) -> None:
        if self.failed is not None:
            raise self.failed
        if self._closed:
            raise ValueError(f"log {self.path} is closed")
        if len(row) != len(self.columns):
            raise ValueError(f"row has {len(row)} values, header has {len(self.columns)}")
        self._put(lambda: self._writer.writerow([cell_text(v) for v in row]))

    def _put(self, write: Callable[[], object]) -> None:
        """One row: ``write`` it to the file (created by the first row) and flush it. A failing disk
        closes the file and raises the writer's ``OutputError``, which every later row raises too."""
        if self._file is None:
            self._create()
        assert self._file is not None
        try:
            write()
            self._file.flush()
        except OSError as err:
            file, self._file = self._file, None
            try:
                file.close()
            except OSError:
                pass
            raise self._failure(err) from None
        self.rows += 1

    def close(self, **meta_on_close: Any) -> None:
        """Close the file and rewrite the sidecar. Raises ``OutputError`` if that fails, unless a
        write already failed (that error was raised then)."""
        if self._closed:
            return
        self._closed = True
        file, self._file = self._file, None
        if file is None and self.rows == 0:
            return  # never created (lazy, or the write that created it failed)
        try:
            if file is not None:
                file.close()
            self.meta.update(meta_on_close)
            self.meta["rows"] = self.rows
            write_json_atomic(sidecar_path(self.path), self.meta, what=f"{self.what} sidecar")
        except (OSError, OutputError) as err:
            if self.failed is None:
                raise err if isinstance(err, OutputError) else self._failure(err) from None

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
    """Read a log written by ``CsvLogWriter`` -- or, by its ``.gz`` suffix, a gzipped one
    (``bridge.formats.gzlog``).

    A last line cut short (a killed run) is dropped with a warning, as is the rest of a compressed
    stream that ends early; any other row with the wrong number of cells, or a missing required
    column, is a ConfigError naming file:line, and so is a ``.gz`` file that is not gzip or is
    corrupt inside.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise ConfigError(f"cannot read log: {err.strerror or err}", where=str(path)) from err
    warnings: list[str] = []
    if path.suffix.lower() == GZIP_SUFFIX:
        text, warnings = _inflate(path, raw)
    else:
        text = _decode(path, raw)
    nul = text.find("\x00")
    if nul >= 0:
        line = text.count("\n", 0, nul) + 1
        raise ConfigError("contains a NUL byte: this is not a CSV log", where=f"{path}:{line}")
    lines = text.splitlines(keepends=True)
    if not lines:
        raise ConfigError("empty log (no header)", where=str(path))
    try:
        log = _parse_rows(path, text, lines, required)
    except csv.Error as err:
        raise ConfigError(f"not a readable CSV log: {err}", where=str(path)) from None
    log.warnings[:0] = warnings
    return log


GZIP_SUFFIX = ".gz"
MAX_INFLATED = 4 << 30  # a gzipped log that decompresses to more than this is refused (4 GiB)


def _decode(path: Path, data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")  # a byte-order mark (a spreadsheet's export) is dropped
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise ConfigError(
            f"not UTF-8 text (byte 0x{data[err.start]:02x} cannot be decoded)", where=f"{path}:{line}"
        ) from None


def _inflate(path: Path, data: bytes) -> tuple[str, list[str]]:
    """The text of a gzipped log, and a warning if its stream was cut short (a killed run: read to
    where it ends)."""
    if not data.startswith(b"\x1f\x8b"):
        raise ConfigError("not a gzip file (a .gz log starts with the bytes 1f 8b)", where=str(path))
    inflate = zlib.decompressobj(16 + zlib.MAX_WBITS)  # 16+: a gzip header and trailer
    try:
        out = inflate.decompress(data, MAX_INFLATED)
    except zlib.error as err:
        raise ConfigError(f"corrupt gzip data ({err})", where=str(path)) from None
    if inflate.unconsumed_tail:
        raise ConfigError(f"decompresses to more than {MAX_INFLATED >> 30} GiB: not read", where=str(path))
    if inflate.eof:
        return _decode(path, out), []
    cut = out.rfind(b"\n") + 1  # a multi-byte character may be cut in the last, incomplete line
    text = _decode(path, out[:cut]) + out[cut:].decode("utf-8", errors="replace")
    return text, [f"{path}: the compressed stream ends early (the run was cut short); read to its end"]


def _parse_rows(path: Path, text: str, lines: list[str], required: Iterable[str]) -> CsvLog:
    reader = csv.reader(lines)
    columns = next(reader)
    seen: set[str] = set()
    twice = [c for c in columns if c in seen or seen.add(c)]
    if twice:
        raise ConfigError(f"column {twice[0]!r} appears more than once in the header", where=f"{path}:1")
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
    if side.is_file():
        try:
            meta = json.loads(side.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError) as err:
            warnings.append(f"{side}: unreadable sidecar ({err}); ignored")
        if not isinstance(meta, dict):
            warnings.append(f"{side}: the sidecar is not a JSON object; ignored")
            meta = {}
    return CsvLog(path, columns, rows, meta, warnings)
