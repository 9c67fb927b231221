"""Which files of a results folder arnn-cosim wrote: a journal signed with a key only it holds.

Every file a command writes into its results folder (atomically, :mod:`cosim.results.atomic`) is
recorded, as soon as it is complete, in the folder's journal ``.arnn-cosim.journal``: one line
per file with its path inside the folder, its size and its SHA-256, and an HMAC-SHA256 of the
three under this user's key.  A line is *proof* that arnn-cosim wrote that file with those bytes;
a file is *ours* when a valid line names it and the file still has that size and checksum.
Nothing else is ever deleted: not a file a forged or copied manifest lists (no valid HMAC), not a
result the user edited afterwards (another checksum), not the results of an older arnn-cosim
(no journal).

The journal's first line names the command that owns the folder (``run``, ``sweep``), signed
the same way, so one command never takes over another's results.

The key is 32 random bytes in ``$ARNN_COSIM_STATE_DIR/ownership.key`` (default
``$XDG_STATE_HOME/arnn-cosim``, else ``~/.local/state/arnn-cosim``), created on first use with
mode 0600.  Results copied from another user or machine are therefore not provably ours there:
they are kept, and the command asks for ``--force`` (or another folder) before writing beside
them.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import os
import secrets
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import OutputError
from cosim.results.atomic import atomic_write_text
from cosim.results.manifest import sha256_of

JOURNAL_NAME = ".arnn-cosim.journal"
KEY_NAME = "ownership.key"
_HEADER, _FILE = "arnn-cosim-journal-1", "F"


def state_dir() -> Path:
    """Where the key lives: ``$ARNN_COSIM_STATE_DIR``, ``$XDG_STATE_HOME/arnn-cosim`` or
    ``~/.local/state/arnn-cosim``."""
    if os.environ.get("ARNN_COSIM_STATE_DIR"):
        return Path(os.environ["ARNN_COSIM_STATE_DIR"])
    base = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(base) / "arnn-cosim"


def key() -> bytes:
    """This user's key (created, mode 0600, on first use).

    Raises
    ------
    OutputError
        The key cannot be read or created (an unwritable home): the message says how to point
        ``ARNN_COSIM_STATE_DIR`` elsewhere.
    """
    path = state_dir() / KEY_NAME
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        data = b""
    except OSError as e:
        raise OutputError(f"cannot read arnn-cosim's key {path} ({e.strerror or e}); set "
                          "ARNN_COSIM_STATE_DIR to a writable folder of yours") from None
    if len(data) == 64:
        return bytes.fromhex(data.decode("ascii"))
    if data:
        raise OutputError(f"{path} is not an arnn-cosim key (it should hold 64 hex digits); remove it "
                          "(results written with it are then no longer provably arnn-cosim's)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except FileExistsError:  # another process created it meanwhile
        return key()
    except OSError as e:
        raise OutputError(f"cannot create arnn-cosim's key {path} ({e.strerror or e}); set "
                          "ARNN_COSIM_STATE_DIR to a writable folder of yours") from None
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(secrets.token_hex(32))
        f.flush()
        os.fsync(f.fileno())
    return key()


def _mac(secret: bytes, *fields: str) -> str:
    return hmac.new(secret, "\0".join(fields).encode("utf-8"), hashlib.sha256).hexdigest()


@dataclass
class Journal:
    """What a folder's journal proves: the owning command and ``{path inside: (size, sha256)}``.

    ``valid`` is False when the file ``.arnn-cosim.journal`` exists but is not a journal signed
    with this user's key (then it proves nothing and is itself a file arnn-cosim did not write).
    """

    command: str | None = None
    files: dict[str, tuple[int, str]] = field(default_factory=dict)
    valid: bool = True

    def owns(self, folder: Path, rel: str) -> bool:
        """Whether ``folder/rel`` is a file this journal proves, with the recorded size and checksum."""
        entry = self.files.get(rel)
        path = folder / rel
        if entry is None or not path.is_file() or path.is_symlink():
            return False
        size, digest = entry
        try:
            return path.stat().st_size == size and sha256_of(path) == digest
        except OSError:
            return False


def read(folder: Path, name: str = JOURNAL_NAME) -> Journal:
    """The journal of ``folder`` (empty and valid when there is none); ``name``: another record
    of the same form (a single file's, :func:`claim_file`)."""
    path = folder / name
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return Journal()
    except (OSError, UnicodeDecodeError):
        return Journal(valid=False)
    secret = key()
    lines = text.split("\n")
    complete = lines[:-1]  # a last line without its newline was torn by a crash: it proves nothing
    if not complete:
        return Journal(valid=False)
    head = complete[0].split(" ")
    if len(head) != 3 or head[0] != _HEADER or not hmac.compare_digest(head[1], _mac(secret, _HEADER, head[2])):
        return Journal(valid=False)
    journal = Journal(command=head[2])
    for line in complete[1:]:
        parts = line.split(" ", 4)
        if len(parts) != 5 or parts[0] != _FILE:
            return Journal(valid=False)
        _, mac, size, digest, rel = parts
        if not hmac.compare_digest(mac, _mac(secret, _FILE, size, digest, rel)):
            return Journal(valid=False)
        journal.files[rel] = (int(size), digest)
    return journal


def _line_safe(rel: str) -> str:
    if "\n" in rel or "\r" in rel or not rel or rel.startswith("/"):
        raise OutputError(f"cannot record the file name {rel!r} in the results journal")
    return rel


def start(folder: Path, command: str, keep: Iterable[tuple[str, tuple[int, str]]] = (),
          name: str = JOURNAL_NAME) -> None:
    """Write a new journal for ``command`` that still records ``keep`` (``(path, (size, sha256))``)."""
    secret = key()
    lines = [f"{_HEADER} {_mac(secret, _HEADER, command)} {command}"]
    for rel, (size, digest) in keep:
        lines.append(f"{_FILE} {_mac(secret, _FILE, str(size), digest, _line_safe(rel))} {size} {digest} {rel}")
    atomic_write_text(folder / name, "\n".join(lines) + "\n", record=False)


def record(folder: Path, path: Path) -> None:
    """Append the proof that arnn-cosim wrote ``path`` (inside ``folder``) as it is now."""
    rel = _line_safe(path.relative_to(folder).as_posix())
    size, digest = path.stat().st_size, sha256_of(path)
    line = f"{_FILE} {_mac(key(), _FILE, str(size), digest, rel)} {size} {digest} {rel}\n"
    with open(folder / JOURNAL_NAME, "a", encoding="utf-8") as f:
        f.write(line)
        f.flush()
        os.fsync(f.fileno())


def remove_journal(folder: Path) -> None:
    """Remove the folder's journal (only once every file it proves is gone)."""
    with contextlib.suppress(FileNotFoundError):
        (folder / JOURNAL_NAME).unlink()


def _sidecar(path: Path) -> str:
    return f".{path.name}.arnn-cosim"


def claim_file(path: Path, command: str) -> None:
    """Record, beside ``path`` (``.<name>.arnn-cosim``), that ``command`` wrote it as it is now: for
    a single file a command writes outside a results folder of its own (an SSP file)."""
    path = Path(path)
    start(path.parent, command, [(path.name, (path.stat().st_size, sha256_of(path)))], name=_sidecar(path))


def may_replace(path: Path) -> bool:
    """Whether ``path`` is absent, or a file :func:`claim_file` recorded and that is unchanged since."""
    path = Path(path)
    if not (path.exists() or path.is_symlink()):
        return True
    return read(path.parent, _sidecar(path)).owns(path.parent, path.name)
