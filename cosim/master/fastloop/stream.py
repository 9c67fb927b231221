"""Recorded rows streamed to disk, so that a long run's memory stays bounded.

Recording 40 signals at every step of a 10^6-step run is 320 MB of float64 in
memory.  Decimation (``record_every``) divides that; streaming removes it: the
master hands over the rows recorded in each chunk (:func:`drain`, called
between chunks of :func:`cosim.master.stepper.advance` or
:func:`cosim.master.fastloop.advance_fast`), which are appended to one file, and the
row buffer is reused from row 0.  Resident memory then holds one chunk's rows
however long the run; the result's arrays are read-only memory maps of the
file, read from disk when used.

The file is a standard NumPy ``.npy`` (``numpy.load`` reads it), float64,
shape ``(n_rows, 1 + n_signals)``: column 0 the time ``t_k = t0 + k h``, then
the signals in recording order.  Its header has a fixed size of
:data:`HEADER_BYTES`, written with a zero row count first and rewritten with
the final count by :meth:`RowStream.close`, so a file left by a killed
process reads back as zero rows rather than garbage, and appending never
moves data.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import CosimError

#: Size of the ``.npy`` header (magic, version, length, the dict padded with spaces): fits any shape.
HEADER_BYTES = 128
_MAGIC = b"\x93NUMPY\x01\x00"


def _header(n_rows: int, n_cols: int) -> bytes:
    text = "{'descr': '<f8', 'fortran_order': False, 'shape': (%d, %d), }" % (n_rows, n_cols)
    body_len = HEADER_BYTES - len(_MAGIC) - 2
    body = text.ljust(body_len - 1).encode("latin1") + b"\n"
    if len(body) != body_len:
        raise CosimError(f"npy header for shape ({n_rows}, {n_cols}) does not fit in {HEADER_BYTES} bytes")
    return _MAGIC + body_len.to_bytes(2, "little") + body


class RowStream:
    """Append ``(time, row)`` blocks to an ``.npy`` file.

    Parameters
    ----------
    path
        The ``.npy`` file (created or overwritten; its folder must exist).
    n_signals
        Signals per row (the row width without the time column).

    Examples
    --------
    >>> s = RowStream(tmp / "rows.npy", 2)           # doctest: +SKIP
    >>> s.append(np.array([0.0, 0.1]), np.ones((2, 2)))
    >>> data = s.close()                             # (2, 3) memory map: time, then the signals
    """

    def __init__(self, path: str | Path, n_signals: int) -> None:
        self.path = Path(path)
        self.n_cols = 1 + int(n_signals)
        self.n_rows = 0
        self._file = open(self.path, "wb")  # noqa: SIM115 (closed by close())
        self._file.write(_header(0, self.n_cols))

    def append(self, times: np.ndarray, rows: np.ndarray) -> None:
        """Write ``len(times)`` rows: ``times[i]`` then ``rows[i, :]``."""
        m = len(times)
        if m == 0:
            return
        if rows.shape != (m, self.n_cols - 1):
            raise CosimError(f"RowStream.append: rows has shape {rows.shape}, expected ({m}, {self.n_cols - 1})")
        block = np.empty((m, self.n_cols))
        block[:, 0] = times
        block[:, 1:] = rows
        self._file.write(block.tobytes())
        self.n_rows += m

    def close(self) -> np.ndarray:
        """Write the final row count into the header; return the data as a read-only memory map
        (an empty array when no row was written: a zero-size file region cannot be mapped)."""
        if not self._file.closed:
            self._file.flush()
            self._file.seek(0)
            self._file.write(_header(self.n_rows, self.n_cols))
            self._file.close()
        if self.n_rows == 0:
            return np.empty((0, self.n_cols))
        return np.load(self.path, mmap_mode="r")

    def __enter__(self) -> RowStream:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def drain(plan: Any, stream: RowStream) -> None:
    """Move the rows recorded so far out of ``plan`` (a :class:`cosim.master.stepper.StepState`) into
    ``stream`` and restart its row buffer at row 0 (call it between chunks of the loop)."""
    n = plan.n_rows
    stream.append(plan.times[:n], plan.rows[:n])
    plan.n_rows = 0


def chunk_rows(chunk: int, record_every: int) -> int:
    """Rows a row buffer needs for one chunk of ``chunk`` steps when it is drained after each chunk:
    the multiples of ``record_every`` in any ``chunk`` consecutive steps, plus the last point."""
    return -(-chunk // record_every) + 1
