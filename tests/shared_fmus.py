"""The one helper that builds the FMUs of tests/cosim, tests/sweep and tests/fastloop.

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
