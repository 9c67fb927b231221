"""Session fixtures of the interop tests: the five FMUs, built once, and the third-party tools.

The FMUs are built with ``fmu_src.build_fmu`` from the specs the plant and controller packages
publish (``plant.fmu_spec.manipulator_spec``, ``controller.fmu_spec.*_spec``) into one
session folder.  A tool that is genuinely not installed skips its tests with the reason and
the command that installs it (``pytest.skip``); in CI all of them are installed.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from interop_tools import ToolUnavailable, import_ecospy, import_libcosim

#: model identifier -> (module, spec function); the plant takes the paper arm.
SPECS = {
    "ManipulatorPlant": ("plant.fmu_spec", "manipulator_spec"),
    "ARNNController": ("controller.fmu_spec", "arnn_spec"),
    "RBFNNController": ("controller.fmu_spec", "rbfnn_spec"),
    "BacksteppingController": ("controller.fmu_spec", "backstepping_spec"),
    "PDController": ("controller.fmu_spec", "pd_spec"),
}
CONTROLLERS = tuple(k for k in SPECS if k != "ManipulatorPlant")


def model_spec(identifier: str):
    """The :class:`fmu_src.spec.ModelSpec` of one of :data:`SPECS`."""
    import importlib

    module, fn = SPECS[identifier]
    if identifier == "ManipulatorPlant":
        import plant

        return getattr(importlib.import_module(module), fn)(plant.paper_arm())
    return getattr(importlib.import_module(module), fn)()


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory) -> dict[str, Path]:
    """Model identifier -> built ``.fmu`` (all five, n = 3, default parameters)."""
    from fmu_src import build_fmu

    out = tmp_path_factory.mktemp("interop_fmus")
    return {ident: Path(build_fmu(model_spec(ident), out)) for ident in SPECS}


@pytest.fixture(scope="session")
def libcosim():
    try:
        return import_libcosim()
    except ToolUnavailable as exc:
        pytest.skip(f"libcosim is not available here: {exc}")


@pytest.fixture(scope="session")
def ecospy():
    try:
        return import_ecospy()
    except ToolUnavailable as exc:
        pytest.skip(f"Ecos is not available here: {exc}")
