"""Atomic file writing: a file is either absent, the old version, or complete.

Every result file is written to a temporary file in the destination folder,
flushed and ``fsync``-ed, then moved over the destination with
:func:`os.replace` (atomic on POSIX and on Windows for a same-volume move).
A crash or a Ctrl-C in the middle of writing leaves at most a stray
``.<name>.*.tmp`` file, never a half-written result.

A file is created with the permissions any new file gets from the user's umask
(``0o666 & ~umask``), not the ``0o600`` of a bare temporary file.

Whoever must know which files were written (:class:`cosim.results.output.OutputFolder`, which
records each one in its folder's ownership journal) registers a callback with :func:`watching`;
it is called with the path of every file completed here, in the thread that wrote it.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

_watchers: list[Callable[[Path], None]] = []
_watchers_lock = threading.Lock()


@contextlib.contextmanager
def watching(callback: Callable[[Path], None]) -> Iterator[None]:
    """Call ``callback(path)`` after every file this module completes, while the block runs."""
    with _watchers_lock:
        _watchers.append(callback)
    try:
        yield
    finally:
        with _watchers_lock:
            _watchers.remove(callback)


def current_umask() -> int:
    """The process's umask, read without changing it (``/proc/self/status`` on Linux)."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore at once
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", encoding: str | None = "utf-8",
                record: bool = True) -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` only when the block ends without error.

    Parameters
    ----------
    path
        Destination file.  Its folder is created if missing.
    mode
        ``"w"`` (text) or ``"wb"`` (binary).
    encoding
        Text encoding (ignored in binary mode).
    record
        Tell the :func:`watching` callbacks (False for a file that records the others).

    Yields
    ------
    file
        The open temporary file; write to it as to ``path``.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', not {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as f:
            yield f
            f.flush()
            if hasattr(os, "fchmod"):
                os.fchmod(f.fileno(), 0o666 & ~current_umask())
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    if record:
        with _watchers_lock:
            watchers = list(_watchers)
        for callback in watchers:
            callback(path)


def atomic_write_text(path: str | os.PathLike, text: str, record: bool = True) -> Path:
    """Write ``text`` to ``path`` atomically; return the path."""
    with atomic_open(path, "w", record=record) as f:
        f.write(text)
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return the path."""
    with atomic_open(path, "wb") as f:
        f.write(data)
    return Path(path)
