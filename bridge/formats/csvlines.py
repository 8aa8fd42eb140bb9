"""CSV logs whose rows arrive as text: ``sim.infra.csvlog.CsvLogWriter`` with ``write_line``.

A drive log row has some 155 cells; ``CsvLogWriter.write`` turns each into text on its own
(``cell_text``), which costs more than the rest of a dry-run's cycle. ``bridge.drivelog`` formats
the row at once (``DriveLogWriter.line``: exactly the text ``write(row)`` would put in the file)
and hands it over here, with the rules of ``write`` kept: the file is created by the first row
(``lazy``), each row is flushed as it is written, a failed write raises ``OutputError`` naming the
rows already on disk, a closed log refuses rows.
"""

from __future__ import annotations

from sim.infra.csvlog import CsvLogWriter

__all__ = ["LineCsvLogWriter"]


class LineCsvLogWriter(CsvLogWriter):
    """``CsvLogWriter`` that also takes a row already formatted (one CSV line ending in "\\n")."""

    def write_line(self, line: str) -> None:
        if self.failed is not None:
            raise self.failed
        if self._closed:
            raise ValueError(f"log {self.path} is closed")
        self._put(lambda: self._file.write(line))  # type: ignore[union-attr]  (open once _put runs it)
