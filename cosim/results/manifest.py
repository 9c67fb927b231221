"""Manifests: a set of result files is complete and unaltered, or it is refused.

A manifest is a JSON file listing each file of a set with its size, SHA-256 and, for tables,
its row count.  It is written *last*, after every file of the set (each written atomically), and
an older manifest of the same set is removed *first*; so a save that is interrupted at any point
leaves either the previous complete set with its manifest, or files without a manifest, which
:func:`verify` refuses.  Files a manifest lists that are later changed, truncated or replaced by
another invocation's no longer match it and are refused too.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from collections.abc import Mapping
from pathlib import Path

from cosim.errors import ResultFileError
from cosim.results.atomic import atomic_write_text

FORMAT = "arnn-cosim manifest"
VERSION = 1


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def begin(path: Path) -> None:
    """Remove the manifest at ``path`` before the files it covers are rewritten."""
    with contextlib.suppress(FileNotFoundError):
        path.unlink()


def commit(path: Path, files: Mapping[str, Path], rows: Mapping[str, int] | None = None,
           extra: Mapping[str, object] | None = None) -> Path:
    """Write the manifest of ``files`` (key -> path, stored relative to the manifest's folder).

    ``rows`` gives the row count of table files, checked again by :func:`verify`.
    """
    rows = rows or {}
    entries = {}
    for key, p in files.items():
        p = Path(p)
        entries[key] = {"path": str(p.relative_to(path.parent)), "bytes": p.stat().st_size,
                        "sha256": sha256_of(p), **({"rows": int(rows[key])} if key in rows else {})}
    doc = {"format": FORMAT, "version": VERSION, "files": entries, **(extra or {})}
    return atomic_write_text(path, json.dumps(doc, indent=2, allow_nan=False) + "\n")


def verify(path: Path) -> dict:
    """Check every file the manifest at ``path`` lists; return the manifest.

    Raises
    ------
    ResultFileError
        No manifest (an incomplete save, or files from elsewhere), an unreadable one, or a listed
        file missing, of another size or with another checksum.
    """
    if not path.is_file():
        raise ResultFileError(
            f"{path} is missing: the result set in {path.parent} is incomplete (a save was "
            "interrupted) or was not written by this project; run it again")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        files = doc["files"]
        if doc.get("format") != FORMAT or not isinstance(files, dict):
            raise ValueError("not a manifest")
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ResultFileError(f"{path} is not a readable manifest ({e}); run it again") from None
    for key, entry in files.items():
        p = path.parent / entry["path"]
        if not p.is_file():
            raise ResultFileError(f"{p} listed in {path.name} is missing: the result set is damaged; run it again")
        if p.stat().st_size != entry["bytes"] or sha256_of(p) != entry["sha256"]:
            raise ResultFileError(
                f"{p} does not match {path.name} (changed, truncated or written by another "
                "invocation): the result set is mixed or damaged; run it again")
    return doc
