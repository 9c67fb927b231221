"""The FMU folder of a command: never overwrite an FMU that arnn-cosim did not build there.

The packager (``fmu_src.build_fmu``) reuses an FMU whose GUID is current and otherwise writes
``<id>.fmu`` anew, whatever was there.  Beside every FMU it builds it writes a record
``.<id>.fmu.sha256`` (the FMU's SHA-256 and GUID): that record is how the build cache marks its
own.  Before a command builds into a folder, :func:`check_fmu_folder` looks at each FMU it will
build there:

* none there: it is built;
* there, with a record that matches its bytes: arnn-cosim's own, reused or rebuilt;
* there, with a record that no longer matches (the file was damaged, or replaced): kept, renamed
  to ``<id>.fmu.changed-<time>``, with a note, and built again;
* there without a record (the user's own FMU, or one copied without its record): refused, with
  what to do; nothing is built or changed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from pathlib import Path

from cosim.errors import OutputError
from cosim.results.manifest import sha256_of
from cosim.results.placement import check_placement, results_in


def build_record(fmu: Path) -> Path:
    """The packager's record beside ``fmu`` (``fmu_src.package``: ``.<name>.sha256``)."""
    return fmu.with_name(f".{fmu.name}.sha256")


def built_here(fmu: Path) -> bool | None:
    """True: ``fmu`` is as arnn-cosim built it; False: its record no longer matches; None: no record."""
    try:
        recorded = build_record(fmu).read_text(encoding="ascii").split()[0]
    except (OSError, UnicodeDecodeError, IndexError):
        return None
    return sha256_of(fmu) == recorded


def check_fmu_folder(fmu_dir: str | Path, identifiers: Iterable[str], log: Callable[..., None] = print,
                     what: str = "--fmu-dir") -> None:
    """Make ``fmu_dir`` safe to build ``<id>.fmu`` into for every identifier (module docstring).

    Raises
    ------
    OutputError
        The folder lies among sources or results (:func:`~cosim.results.placement.check_placement`),
        or holds an FMU (or anything else) at one of the paths that arnn-cosim did not build.
    """
    folder = Path(fmu_dir)
    check_placement(folder, None, what)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{what} {folder} is a file, not a folder; choose another {what}")
    owner, _ = results_in(folder)
    if owner is not None:
        raise OutputError(f"{what} {folder} holds the results of 'arnn-cosim {owner}': the FMUs would mix with "
                          f"them; choose another {what}")
    for ident in dict.fromkeys(identifiers):
        fmu = folder / f"{ident}.fmu"
        if not (fmu.exists() or fmu.is_symlink()):
            continue
        if fmu.is_symlink() or not fmu.is_file():
            raise OutputError(f"{fmu} is not a file arnn-cosim built (a link or a folder); it is kept: move it "
                              f"away or choose another {what}")
        state = built_here(fmu)
        if state is None:
            raise OutputError(f"{fmu} was not built by arnn-cosim in {folder} (no build record "
                              f"{build_record(fmu).name} beside it), so it is not overwritten: move it away, "
                              f"or choose another {what}")
        if state is False:
            aside = fmu.with_name(f"{fmu.name}.changed-{time.strftime('%Y%m%d-%H%M%S')}")
            fmu.rename(aside)
            log(f"note: {fmu} changed since arnn-cosim built it (damaged or replaced); it is kept as "
                f"{aside.name} and built again", flush=True)
