"""CSV logs compressed as they are written: ``--log FILE.csv.gz``.

An hour of a 25-servo drive at 100 Hz is 360,000 rows of about a kilobyte; gzipped as it goes it
is some twenty times smaller. The content is exactly the CSV log's (``sim.infra.csvlog``: the same
header, cells and sidecar), inside a gzip stream (RFC 1952) written by ``gzip.GzipFile``.

**A kill leaves a readable file.** After every row the compressor is flushed with
``Z_SYNC_FLUSH`` (zlib's manual: all output so far is emitted and aligned on a byte boundary, so
a decompressor gets every byte written), and the file is flushed to the OS. A run killed with
SIGKILL therefore leaves a gzip member without its trailer (CRC and length) whose deflate data
ends at the last flushed row, or inside the row being written. ``sim.infra.csvlog.read_csv_log``
reads any ``.gz`` log (replay, plot, render, ``--motion``): it decompresses what is there with
``zlib.decompressobj`` (which, unlike ``gzip.open``, hands over the data of a stream that ends
early), says so in a warning, and parses it as a CSV log: a cut last row is dropped with the CSV
reader's own warning. Each flush costs a few bytes; measured on drive logs the file is still
about 20x smaller than the CSV.

The rules of the CSV logs hold: the path is checked when the writer is made (before anything
runs or moves), the file and its sidecar (``FILE.csv.gz.meta.json``, as
``sim.infra.csvlog.sidecar_path`` names it) are created by the first row, never over an input of
the run, an existing file only with ``force``.
"""

from __future__ import annotations

import csv
import gzip
import io
import zlib
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from sim.infra.csvlog import cell_text, sidecar_path, write_json_atomic
from sim.infra.errors import OutputError
from sim.infra.paths import check_output, open_output
from sim.trajectory import TrajectoryLog

__all__ = ["GzipCsvLogWriter", "GzipTrajectoryLog", "is_gzip"]

SUFFIX = ".gz"
LEVEL = 6  # gzip's default: about 20x on drive logs at some 30 us a row


def is_gzip(path: str | Path) -> bool:
    return Path(path).suffix.lower() == SUFFIX


class GzipCsvLogWriter:
    """``sim.infra.csvlog.CsvLogWriter``'s interface and rules, gzipped (see the module):
    ``write(row)``, ``rows``, ``created``, ``path``, ``failed``, an idempotent ``close(**meta)``
    that rewrites the sidecar, a context manager. The file is created by the first row."""

    def __init__(
        self,
        path: str | Path,
        columns: Sequence[str],
        meta: Mapping[str, Any],
        *,
        force: bool = False,
        inputs: Iterable[str | Path] = (),
        what: str = "log",
        level: int = LEVEL,
    ):
        self.path = Path(path)
        self.columns = list(columns)
        self.meta: dict[str, Any] = dict(meta)
        self.meta.setdefault("columns", self.columns)
        self.meta.setdefault("compression", "gzip")
        self.what, self.force, self.level = what, force, level
        self.rows = 0
        self.failed: OutputError | None = None
        self._raw: Any = None
        self._gz: gzip.GzipFile | None = None
        self._closed = False
        self._made = False
        check_output(self.path, what=what, force=force, inputs=inputs, companions=[sidecar_path(self.path)])

    @property
    def created(self) -> bool:
        """Whether the file exists yet (it is created by the first row)."""
        return self._made

    def _create(self) -> None:
        try:
            raw = open_output(self.path, force=self.force, what=self.what, binary=True)
        except FileExistsError:
            raise OutputError(
                f"the {self.what} already exists: pass --force to overwrite it, or choose another path",
                where=str(self.path),
            ) from None
        try:
            write_json_atomic(sidecar_path(self.path), self.meta, what=f"{self.what} sidecar")
            # mtime=0: the bytes depend on the rows only; the name is left out of the header
            gz = gzip.GzipFile(filename="", mode="wb", compresslevel=self.level, fileobj=raw, mtime=0)
            self._text = io.StringIO()
            self._writer = csv.writer(self._text, lineterminator="\n")
            self._raw, self._gz = raw, gz
            self._emit(self.columns)
        except BaseException as err:
            self._gz = None
            try:
                raw.close()
            except OSError:
                pass
            if isinstance(err, OSError):
                raise self._failure(err) from None
            raise
        self._made = True

    def _emit(self, cells: Sequence[str]) -> None:
        """One row into the stream, then flushed through to the OS (the module's kill rule)."""
        assert self._gz is not None
        self._text.seek(0)
        self._text.truncate()
        self._writer.writerow(cells)
        self._gz.write(self._text.getvalue().encode("utf-8"))
        self._gz.flush(zlib.Z_SYNC_FLUSH)  # also flushes the file object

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
        if self._gz is None:
            self._create()
        try:
            self._emit([cell_text(v) for v in row])
        except OSError as err:
            self._abandon()
            raise self._failure(err) from None
        self.rows += 1

    def _abandon(self) -> None:
        """After a failed write: drop the stream (what reached the disk stays readable)."""
        self._gz = None
        raw, self._raw = self._raw, None
        try:
            raw.close()
        except OSError:
            pass

    def close(self, **meta_on_close: Any) -> None:
        """End the gzip member (its trailer makes the file whole), close it and rewrite the sidecar.
        Raises ``OutputError`` if that fails, unless a write already failed (raised then)."""
        if self._closed:
            return
        self._closed = True
        gz, self._gz = self._gz, None
        if gz is None and self.rows == 0:
            return  # never created
        try:
            if gz is not None:
                gz.close()  # the trailer; the file object stays ours
                self._raw.close()
            self.meta.update(meta_on_close)
            self.meta["rows"] = self.rows
            write_json_atomic(sidecar_path(self.path), self.meta, what=f"{self.what} sidecar")
        except (OSError, OutputError) as err:
            if self.failed is None:
                raise err if isinstance(err, OutputError) else self._failure(err) from None

    def __enter__(self) -> GzipCsvLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class GzipTrajectoryLog(TrajectoryLog):
    """``simulate --log FILE.csv.gz``: the trajectory log, gzipped as it goes."""

    writer_class = GzipCsvLogWriter
