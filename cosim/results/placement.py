"""Where a command may put its results: not among sources, not in the FMU folder, not in another's results.

:func:`check_placement` refuses, with the reason, an output folder that is

* inside a Python package (a folder with ``__init__.py``, such as ``plant/`` or an installed
  package) or inside a ``.git`` folder;
* this project's source tree itself (``--out .`` from the repository), a folder holding it, or
  inside one of its source folders (:data:`SOURCE_FOLDERS`: ``docs/``, ``tests/``, ...);
  ``results/``, ``build/`` and any new folder beside them are fine;
* the FMU folder, inside it, or a folder that holds it;
* inside another results folder, in a place where that folder keeps its own files (``sweep
  --out results/runs`` when ``results/`` holds a run's results); a results folder of its own
  nested in another (``results/sweep`` in ``results/``) is fine.

A results folder that belongs to *another command* is refused by
:class:`cosim.results.output.OutputFolder`, which reads its journal.
"""

from __future__ import annotations

import json
from pathlib import Path

from cosim.errors import OutputError
from cosim.results import ownership

#: The top-level folders of this project's source tree (the sources, the environment, git).
SOURCE_FOLDERS = (".ci", ".git", ".venv", "benchmarks", "controller", "cosim", "docs", "examples",
                  "fmu_src", "plant", "tests")


def source_root() -> Path | None:
    """The project's source tree when it runs from one (an editable install), else None."""
    root = Path(__file__).resolve().parents[2]
    return root if (root / "pyproject.toml").is_file() and (root / "cosim").is_dir() else None


def _absolute(path: str | Path) -> Path:
    return Path(path).expanduser().resolve(strict=False)


def check_placement(folder: str | Path, fmu_dir: str | Path | None = None, what: str = "--out") -> Path:
    """Refuse ``folder`` as a results folder if it lies where results do not belong (module docstring).

    Returns the folder's absolute path.

    Raises
    ------
    OutputError
        With the reason and what to do.
    """
    given = Path(folder)
    out = _absolute(folder)
    for a in (out, *out.parents):
        if a.name == ".git":
            raise OutputError(f"{what} {given} is inside the git folder {a}; choose a folder outside it")
        if (a / "__init__.py").is_file():
            raise OutputError(f"{what} {given} is inside the Python package {a}: results there would mix with "
                              "its source files; choose a folder outside it (such as results/)")
    root = source_root()
    if root is not None:
        if out == root or root.is_relative_to(out):
            raise OutputError(f"{what} {given} is {'' if out == root else 'a folder holding '}the project's "
                              f"source tree {root}: results there would mix with its sources; choose a folder "
                              "in it such as results/ or one outside it")
        if out.is_relative_to(root):
            top = out.relative_to(root).parts[0]
            if top in SOURCE_FOLDERS:
                raise OutputError(f"{what} {given} is inside the project's source folder {root / top}; choose "
                                  "a folder such as results/ or one outside the source tree")
    if fmu_dir is not None:
        fmus = _absolute(fmu_dir)
        if out == fmus or out.is_relative_to(fmus):
            raise OutputError(f"{what} {given} is {'' if out == fmus else 'inside '}the FMU folder {fmu_dir}: "
                              "results there would mix with the FMUs; choose another folder")
        if fmus.is_relative_to(out):
            raise OutputError(f"{what} {given} holds the FMU folder {fmu_dir}: the results would mix with the "
                              "FMUs; choose another folder, or another --fmu-dir")
    for a in out.parents:
        owner, files = results_in(a)
        inside = sorted(f for f in files if (a / f).is_relative_to(out))
        if owner is not None and inside:
            raise OutputError(f"{what} {given} is inside the results of 'arnn-cosim {owner}' in {a}, where "
                              f"it keeps its own files ({inside[0]}{', ...' if len(inside) > 1 else ''}); "
                              "choose another folder")
    return out


def results_in(folder: Path) -> tuple[str | None, list[str]]:
    """The command whose results ``folder`` holds and their paths, from its journal or an older
    arnn-cosim's ``manifest.json``; ``(None, [])`` for any other folder."""
    if not folder.is_dir():
        return None, []
    if (folder / ownership.JOURNAL_NAME).is_file():
        journal = ownership.read(folder)
        if journal.valid and journal.command:
            return journal.command, list(journal.files)
    try:
        doc = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
        if doc.get("format") == "arnn-cosim manifest" and "command" in doc:
            return str(doc["command"]), [str(e["path"]) for e in doc["files"].values()]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    return None, []
