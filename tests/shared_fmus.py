"""The helpers that build the FMUs of tests/cosim, tests/sweep and tests/fastloop, and set values by type.

Imported as ``tests.shared_fmus`` (the suite runs as ``python -m pytest`` from the repository's
root); the fixtures over it are in tests/conftest.py.
"""

from __future__ import annotations

from pathlib import Path

from fmu_src import build_fmu

ROOT = Path(__file__).resolve().parents[1]
#: Where the tests' FMUs are built (git-ignored; cached by spec hash across sessions).
FMU_CACHE = ROOT / "build" / "test-fmus"
#: The paper's models the co-simulation, study and fast-path tests run.
PAPER_MODELS = ("ManipulatorPlant", "ARNNController", "PDController")


def build_test_fmu(spec, folder: Path = FMU_CACHE) -> Path:
    """``spec`` built (or reused, by spec hash) into ``folder``."""
    return Path(build_fmu(spec, folder))


def set_by_type(slave, description, values: dict[str, float]) -> None:
    """Set ``{name: value}`` on an FMPy slave through the setter of each variable's type: Reals
    with ``setReal``, the Boolean switches with ``setBoolean``, Enumerations and Integers with
    ``setInteger`` (an FMU refuses a value through another type's setter)."""
    by_name = {v.name: v for v in description.modelVariables}
    groups: dict[str, list[tuple[int, float]]] = {}
    for name, value in values.items():
        v = by_name[name]
        groups.setdefault(v.type, []).append((v.valueReference, value))
    for type_name, pairs in groups.items():
        refs = [r for r, _ in pairs]
        if type_name == "Real":
            slave.setReal(refs, [float(x) for _, x in pairs])
        elif type_name == "Boolean":
            slave.setBoolean(refs, [bool(x) for _, x in pairs])
        else:
            slave.setInteger(refs, [int(x) for _, x in pairs])
