"""One invocation owns its output folder: checked before any work, locked while it runs, and it
never deletes or replaces what it did not write.

:class:`OutputFolder` is what a command opens first:

* the folder must lie where results belong (:func:`cosim.results.placement.check_placement`:
  not among sources, not in the FMU folder, not in another results folder's files), and be a
  writable folder (created if missing): refused otherwise (:class:`~cosim.errors.OutputError`,
  exit status 3) *before* any simulation runs, so no work is lost;
* a lock (:mod:`cosim.results.lock`) keeps a second invocation out while the first runs;
* the folder's journal (:mod:`cosim.results.ownership`) says which command owns it and which
  files arnn-cosim wrote there: a folder of another command is refused; a folder holding any
  other file (the user's, a copied or edited result, an older arnn-cosim's results, whose files
  carry no record) is refused unless ``force``, and even then those files are kept (only a file
  at a path the command writes is replaced);
* the files of the folder's previous invocation, and only those the journal proves, are removed
  first (except those under ``keep``, such as the study's run cache), so two invocations never mix;
* every file completed in the folder while it is open is recorded in the journal as it is
  written, so even a killed invocation leaves files that the next one can prove and remove;
* :meth:`OutputFolder.commit` writes ``manifest.json`` (every file of the set with its SHA-256), last.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from cosim.errors import OutputError
from cosim.results import atomic, manifest, ownership
from cosim.results.lock import LOCK_NAME, FolderLock
from cosim.results.placement import check_placement

MANIFEST_NAME = "manifest.json"
#: How many of the files arnn-cosim did not write a refusal names.
SHOWN = 5

__all__ = ["LOCK_NAME", "MANIFEST_NAME", "SHOWN", "OutputFolder", "check_writable", "survey"]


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


def _results_folder(path: Path) -> bool:
    """Whether ``path`` (a folder) is a results folder of its own (journal, lock, or an older
    arnn-cosim's top-level manifest)."""
    if (path / ownership.JOURNAL_NAME).exists() or (path / LOCK_NAME).exists():
        return True
    try:
        doc = json.loads((path / MANIFEST_NAME).read_text(encoding="utf-8"))
        return doc.get("format") == manifest.FORMAT and "command" in doc
    except (OSError, ValueError, AttributeError):
        return False


def survey(folder: Path, journal: ownership.Journal) -> tuple[list[str], list[str]]:
    """``(ours, foreign)``: the files of ``folder`` (paths inside it) the journal proves, and the others.

    The lock and the journal are neither; a results folder nested inside (its own journal,
    lock or manifest) is skipped whole; a symbolic link is never followed and counts as foreign.
    """
    ours, foreign = [], []
    for dirpath, dirnames, filenames in os.walk(folder, followlinks=False):
        here = Path(dirpath)
        kept_dirs = []
        for d in sorted(dirnames):
            sub = here / d
            if sub.is_symlink():
                foreign.append(sub.relative_to(folder).as_posix())
            elif not _results_folder(sub):
                kept_dirs.append(d)
        dirnames[:] = kept_dirs
        for name in sorted(filenames):
            rel = (here / name).relative_to(folder).as_posix()
            if here == folder and name in (LOCK_NAME, ownership.JOURNAL_NAME):
                continue
            (ours if journal.owns(folder, rel) else foreign).append(rel)
    return ours, foreign


class OutputFolder:
    """The output folder of one invocation (a context manager; see the module docstring).

    Parameters
    ----------
    folder
        The folder.
    command
        What writes into it (``"run"``), recorded in the lock, the journal and the manifest.
    log
        Where notes go (a taken-over stale lock, the previous invocation's files removed).
    force
        Write into a folder that holds files arnn-cosim did not write (they are kept; one at a
        path the command writes is replaced).
    fmu_dir
        The FMU folder of the invocation: the results may not be in it, nor hold it.
    keep
        Paths (prefixes inside the folder, such as ``"cache/"``) whose files of an earlier
        invocation are kept and stay recorded.
    """

    def __init__(self, folder: str | Path, command: str, log: Callable[..., None] = print, force: bool = False,
                 fmu_dir: str | Path | None = None, keep: Sequence[str] = ()) -> None:
        self.folder = Path(folder)
        self.command = command
        self.log = log
        self.force = force
        self.fmu_dir = fmu_dir
        self.keep = tuple(keep)
        self._lock = FolderLock(self.folder, command, log)
        self._watch: contextlib.ExitStack | None = None
        self._root: Path | None = None

    @property
    def lock_path(self) -> Path:
        return self._lock.path

    @property
    def manifest_path(self) -> Path:
        return self.folder / MANIFEST_NAME

    def __enter__(self) -> OutputFolder:
        check_placement(self.folder, self.fmu_dir)
        check_writable(self.folder)
        self._root = Path(os.path.abspath(self.folder))
        self._lock.acquire()
        try:
            self._take_over()
            self._watch = contextlib.ExitStack()
            self._watch.enter_context(atomic.watching(self._written))
        except BaseException:
            self._lock.release()
            raise
        return self

    def __exit__(self, *exc) -> None:
        if self._watch is not None:
            self._watch.close()
            self._watch = None
        self._lock.release()

    def check(self) -> None:
        """Every refusal of ``__enter__``, without changing anything (no lock, nothing removed).

        A command calls it first, so that a folder it cannot use is refused before it builds FMUs.
        """
        check_placement(self.folder, self.fmu_dir)
        for parent in (self.folder, *self.folder.parents):
            if parent.exists() and not parent.is_dir():
                raise OutputError(f"output {self.folder} cannot be a folder: {parent} is a file; choose another --out")
        ownership.key()  # the journal will need it: an unusable key is refused now
        if self.folder.is_dir():
            self._inspect()

    def _inspect(self) -> tuple[ownership.Journal, list[str], list[str]]:
        """``(journal, ours, foreign)`` of the folder; refuses another command's folder, and
        files arnn-cosim did not write unless ``force``."""
        journal = ownership.read(self.folder)
        if journal.command not in (None, self.command):
            raise OutputError(f"output folder {self.folder} holds the results of 'arnn-cosim {journal.command}'; "
                              f"choose another --out for '{self.command}' (the two would mix)")
        legacy = self._legacy_command()
        if journal.command is None and legacy not in (None, self.command):
            raise OutputError(f"output folder {self.folder} holds the results of 'arnn-cosim {legacy}'; "
                              f"choose another --out for '{self.command}' (the two would mix)")
        ours, foreign = survey(self.folder, journal)
        if not journal.valid:
            foreign.insert(0, ownership.JOURNAL_NAME)
        if foreign and not self.force:
            shown = ", ".join(foreign[:SHOWN]) + (f" and {len(foreign) - SHOWN} more" if len(foreign) > SHOWN else "")
            older = (" (results of an older arnn-cosim carry no record of who wrote them)"
                     if journal.command is None and legacy is not None else "")
            raise OutputError(
                f"output folder {self.folder} holds {len(foreign)} file{'s' if len(foreign) != 1 else ''} "
                f"arnn-cosim did not write, or that changed since: {shown}{older}; nothing was changed: "
                "choose an empty or new --out, or pass --force to write beside them (they are kept; a "
                "file at a path this command writes is replaced)")
        return journal, ours, foreign

    def _take_over(self) -> None:
        """Check who owns the folder and what else it holds; remove the previous invocation's files."""
        journal, ours, foreign = self._inspect()
        kept = [rel for rel in ours if rel.startswith(self.keep)] if self.keep else []
        removed = 0
        for rel in ours:
            if rel in kept:
                continue
            path = self.folder / rel
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
                removed += 1
            self._prune(path.parent)
        ownership.start(self.folder, self.command, [(rel, journal.files[rel]) for rel in kept])
        if removed:
            self.log(f"note: {self.folder} held the results of an earlier arnn-cosim {self.command}; its "
                     f"{removed} files were removed so the two never mix")
        if foreign:
            self.log(f"note: {self.folder} also holds {len(foreign)} files arnn-cosim did not write; they are kept "
                     "(--force)")

    def _legacy_command(self) -> str | None:
        try:
            doc = json.loads(self.manifest_path.read_text(encoding="utf-8"))
            return str(doc["command"]) if doc.get("format") == manifest.FORMAT else None
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None

    def _prune(self, folder: Path) -> None:
        """Remove ``folder`` and its parents inside the results folder while they are empty."""
        while folder != self.folder and folder.is_relative_to(self.folder):
            try:
                folder.rmdir()
            except OSError:
                return
            folder = folder.parent

    def _written(self, path: Path) -> None:
        """Record ``path`` in the journal if it was written inside this folder (and not in a
        results folder nested in it)."""
        absolute = Path(os.path.abspath(path))
        if self._root is None or not absolute.is_relative_to(self._root):
            return
        for parent in absolute.parents:
            if parent == self._root:
                break
            if (parent / ownership.JOURNAL_NAME).exists():
                return
        ownership.record(self._root, absolute)

    def commit(self, files: Mapping[str, Path], extra: Mapping[str, object] | None = None) -> Path:
        """Write ``manifest.json`` of ``files`` (key -> path inside the folder), last."""
        return manifest.commit(self.manifest_path, files, extra={"command": self.command, **(extra or {})})
