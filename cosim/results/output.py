"""One invocation owns its output folder: checked before any work, locked while it runs.

:class:`OutputFolder` is what a command opens first:

* the folder is created if missing, and refused (:class:`~cosim.errors.OutputError`, exit
  status 3) if it is a file or not writable, *before* any simulation runs, so no work is lost;
* a lock file ``.arnn-cosim.lock`` (created exclusively, holding the process id) keeps a second
  invocation out while the first runs; a lock left by a process that no longer exists is taken
  over, with a note;
* the files of the folder's previous invocation (listed in its ``manifest.json``) are removed
  first, so two invocations never mix their files;
* :meth:`OutputFolder.commit` writes the new ``manifest.json`` (every file with its SHA-256),
  last.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

from cosim.errors import OutputError
from cosim.results import manifest

LOCK_NAME = ".arnn-cosim.lock"
MANIFEST_NAME = "manifest.json"


def check_writable(folder: str | Path) -> Path:
    """Create ``folder`` if needed and prove it writable by writing and removing a file in it.

    Raises
    ------
    OutputError
        ``folder`` or one of its parents is a file, or the folder cannot be created or written.
    """
    folder = Path(folder)
    for parent in (folder, *folder.parents):
        if parent.exists() and not parent.is_dir():
            raise OutputError(f"output {folder} cannot be a folder: {parent} is a file; choose another --out")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test.", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OutputError(f"output folder {folder} is not writable ({e.strerror or e}); "
                          "choose another --out or fix its permissions") from None
    return folder


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutputFolder:
    """The output folder of one invocation (a context manager; see the module docstring).

    Parameters
    ----------
    folder
        The folder.
    command
        What writes into it (``"run"``), recorded in the lock and the manifest.
    log
        Where notes go (a taken-over stale lock, the previous invocation's files removed).
    """

    def __init__(self, folder: str | Path, command: str, log: Callable[..., None] = print) -> None:
        self.folder = Path(folder)
        self.command = command
        self.log = log
        self._locked = False

    @property
    def lock_path(self) -> Path:
        return self.folder / LOCK_NAME

    @property
    def manifest_path(self) -> Path:
        return self.folder / MANIFEST_NAME

    def __enter__(self) -> OutputFolder:
        check_writable(self.folder)
        self._lock()
        try:
            self._clear_previous()
        except BaseException:
            self._unlock()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self._unlock()

    def _lock(self) -> None:
        for _ in range(2):
            try:
                fd = os.open(self.lock_path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
            except FileExistsError:
                try:
                    pid = int(self.lock_path.read_text().split()[0])
                except (OSError, ValueError, IndexError):
                    pid = -1
                if pid > 0 and _alive(pid) and pid != os.getpid():
                    raise OutputError(
                        f"output folder {self.folder} is in use by another arnn-cosim (process {pid}); "
                        "wait for it to finish or choose another --out") from None
                self.log(f"note: {self.lock_path} was left by a process that no longer runs; taking it over")
                with contextlib.suppress(FileNotFoundError):
                    self.lock_path.unlink()
                continue
            with os.fdopen(fd, "w") as f:
                f.write(f"{os.getpid()} {self.command}\n")
            self._locked = True
            return
        raise OutputError(f"cannot take the lock {self.lock_path}; remove it if no arnn-cosim runs")

    def _unlock(self) -> None:
        if self._locked:
            with contextlib.suppress(FileNotFoundError):
                self.lock_path.unlink()
            self._locked = False

    def _clear_previous(self) -> None:
        """Remove the files the previous invocation's manifest lists (never anything else)."""
        if not self.manifest_path.is_file():
            return
        try:
            doc = json.loads(self.manifest_path.read_text(encoding="utf-8"))
            paths = [self.folder / e["path"] for e in doc["files"].values()]
        except (OSError, ValueError, KeyError, TypeError):
            paths = []
        manifest.begin(self.manifest_path)
        removed = 0
        for p in paths:
            if p.resolve().is_relative_to(self.folder.resolve()) and p.is_file():
                p.unlink()
                removed += 1
        self.log(f"note: {self.folder} held the results of an earlier invocation; its {removed} files "
                 "were removed so the two never mix")

    def commit(self, files: Mapping[str, Path], extra: Mapping[str, object] | None = None) -> Path:
        """Write ``manifest.json`` of ``files`` (key -> path inside the folder), last."""
        return manifest.commit(self.manifest_path, files, extra={"command": self.command, **(extra or {})})
