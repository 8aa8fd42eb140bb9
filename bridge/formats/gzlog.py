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

import gzip
import zlib
from pathlib import Path
from typing import BinaryIO

from sim.infra.paths import open_output
from sim.trajectory import TrajectoryLog

from .csvlines import LineCsvLogWriter

__all__ = ["GzipCsvLogWriter", "GzipTrajectoryLog", "is_gzip"]

SUFFIX = ".gz"
LEVEL = 6  # gzip's default: about 20x on drive logs at some 30 us a row


def is_gzip(path: str | Path) -> bool:
    return Path(path).suffix.lower() == SUFFIX


class _GzipText:
    """A text stream into a gzip member: ``write`` compresses, ``flush`` ends the block with
    ``Z_SYNC_FLUSH`` and flushes the file (the module's kill rule), ``close`` writes the trailer."""

    def __init__(self, raw: BinaryIO, level: int):
        self._raw = raw
        # mtime=0: the bytes depend on the rows only; the name is left out of the header
        self._gz = gzip.GzipFile(filename="", mode="wb", compresslevel=level, fileobj=raw, mtime=0)

    def write(self, text: str) -> int:
        return self._gz.write(text.encode("utf-8"))

    def flush(self) -> None:
        self._gz.flush(zlib.Z_SYNC_FLUSH)  # also flushes the file object

    def close(self) -> None:
        try:
            self._gz.close()  # the trailer; the file object stays ours
        finally:
            self._raw.close()


class GzipCsvLogWriter(LineCsvLogWriter):
    """``sim.infra.csvlog.CsvLogWriter`` (its interface, its rules and its code), gzipped (see the
    module). The file is created by the first row (``lazy``, by default)."""

    def __init__(self, path: str | Path, columns, meta, *, level: int = LEVEL, lazy: bool = True, **options):
        self.level = level
        super().__init__(path, columns, {**meta, "compression": "gzip"}, lazy=lazy, **options)

    def _open(self) -> _GzipText:  # type: ignore[override]
        raw = open_output(self.path, force=self.force, what=self.what, binary=True)
        try:
            return _GzipText(raw, self.level)  # type: ignore[arg-type]
        except BaseException:
            raw.close()
            raise


class GzipTrajectoryLog(TrajectoryLog):
    """``simulate --log FILE.csv.gz``: the trajectory log, gzipped as it goes."""

    writer_class = GzipCsvLogWriter
