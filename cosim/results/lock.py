"""The lock of a results folder: which arnn-cosim command writes into it, checked against the process.

The lock file ``.arnn-cosim.lock`` is created exclusively (``O_EXCL``) and holds JSON::

    {"tool": "arnn-cosim", "command": "run", "pid": 4242, "started": "123456789", "host": "lab-pc"}

``started`` is the process's start time (field 22 of ``/proc/<pid>/stat``, clock ticks since
boot), so a lock is held only while *that* process runs: a process id reused by another program
(pid 1 after a reboot, or any pid later) does not keep the folder locked.  A lock without a start
time (an older arnn-cosim wrote ``"<pid> <command>"``) is held only while its process is an
arnn-cosim (its command line says so).  A lock of another host cannot be checked from here; it is
reported with the host, to be removed by hand if nothing runs there.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from cosim.errors import OutputError

LOCK_NAME = ".arnn-cosim.lock"


def process_start(pid: int) -> str | None:
    """The start time of process ``pid`` (``/proc/<pid>/stat`` field 22), or None where unknown."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rfind(")") + 2:].split()  # after the command name, which may hold spaces
    return fields[19] if len(fields) > 19 else None


def alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (``kill(pid, 0)``)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:
        return False
    return True


def is_arnn_cosim(pid: int) -> bool | None:
    """Whether process ``pid`` runs arnn-cosim (its command line), None where that is unknown."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return None
    return any(b"arnn-cosim" in a or b"cosim.commands" in a for a in argv)


@dataclass(frozen=True)
class Holder:
    """Who holds a lock."""

    command: str
    pid: int
    started: str | None
    host: str | None

    def describe(self) -> str:
        where = f" on host {self.host}" if self.host and self.host != socket.gethostname() else ""
        return f"arnn-cosim {self.command} (process {self.pid}{where})"

    def running(self) -> bool | None:
        """Whether the holder still runs: True, False, or None when it cannot be checked here."""
        if self.host and self.host != socket.gethostname():
            return None
        if not alive(self.pid):
            return False
        if self.started is not None:
            now = process_start(self.pid)
            return True if now is None else now == self.started
        ours = is_arnn_cosim(self.pid)
        return True if ours is None else ours


def parse(text: str) -> Holder | None:
    """The holder a lock file names, or None if the text is not an arnn-cosim lock."""
    try:
        doc = json.loads(text)
    except ValueError:
        doc = None
    if isinstance(doc, dict):
        if doc.get("tool") != "arnn-cosim" or not isinstance(doc.get("pid"), int):
            return None
        started = doc.get("started")
        return Holder(str(doc.get("command", "?")), doc["pid"], None if started is None else str(started),
                      doc.get("host"))
    parts = text.split()  # an older arnn-cosim's "<pid> <command>"
    if len(parts) == 2 and parts[0].isdigit():
        return Holder(parts[1], int(parts[0]), None, None)
    return None


class FolderLock:
    """The lock of ``folder`` for ``command``: ``acquire()`` takes it, ``release()`` gives it back."""

    def __init__(self, folder: Path, command: str, log: Callable[..., None] = print) -> None:
        self.path = Path(folder) / LOCK_NAME
        self.command = command
        self.log = log
        self.held = False

    def acquire(self) -> None:
        """Take the lock, or raise :class:`~cosim.errors.OutputError` naming who holds it.

        A lock whose process no longer runs is taken over, with a note.
        """
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
            except FileExistsError:
                self._check_existing()
                continue
            me = {"tool": "arnn-cosim", "command": self.command, "pid": os.getpid(),
                  "started": process_start(os.getpid()), "host": socket.gethostname()}
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(json.dumps(me) + "\n")
            self.held = True
            return
        raise OutputError(f"cannot take the lock {self.path}; remove it if no arnn-cosim writes into "
                          f"{self.path.parent}")

    def _check_existing(self) -> None:
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return  # released meanwhile: try again
        except (OSError, UnicodeDecodeError) as e:
            raise OutputError(f"cannot read the lock {self.path} ({e}); remove it if no arnn-cosim "
                              "writes there") from None
        holder = parse(text)
        if holder is None:
            raise OutputError(f"{self.path} is not an arnn-cosim lock (it holds {text[:60]!r}); it is kept: "
                              "remove it if no arnn-cosim writes into this folder, or choose another --out")
        running = holder.running()
        if running and holder.pid == os.getpid() and holder.started == process_start(os.getpid()):
            running = False  # left by this very process (an earlier call that did not release it)
        if running is None:
            raise OutputError(f"output folder {self.path.parent} is locked by {holder.describe()}, which "
                              "cannot be checked from here; wait for it, or remove the lock if it no "
                              "longer runs, or choose another --out")
        if running:
            raise OutputError(f"output folder {self.path.parent} is in use by {holder.describe()}; wait "
                              "for it to finish or choose another --out")
        self.log(f"note: {self.path} was left by {holder.describe()}, which no longer runs; taking it over")
        with contextlib.suppress(FileNotFoundError):
            self.path.unlink()

    def release(self) -> None:
        """Remove the lock if this object holds it."""
        if self.held:
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()
            self.held = False
