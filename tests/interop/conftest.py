"""Session fixtures of the interop tests: the five FMUs, built once, the tools, the master's runs.

The FMUs are built with ``fmu_src.build_fmu`` from the specs the plant and controller packages
publish (``plant.fmu_spec.manipulator_spec``, ``controller.fmu_spec.*_spec``) into one
session folder.  A tool that is genuinely not installed skips its tests with the reason and
the command that installs it (``pytest.skip``); in CI all of them are installed.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from interop_setup import PARAMETERS, SPECS, master_jacobi_run, model_spec
from fmi_sim_tool import fmi_sim_executable
from interop_tools import ToolUnavailable, import_ecospy, import_libcosim


@pytest.fixture(scope="session")
def fmu_paths(tmp_path_factory) -> dict[str, Path]:
    """Model identifier -> built ``.fmu`` (all five, n = 3, default parameters)."""
    from fmu_src import build_fmu

    out = tmp_path_factory.mktemp("interop_fmus")
    return {ident: Path(build_fmu(model_spec(ident), out)) for ident in SPECS}


@pytest.fixture(scope="session")
def loop_fmus(fmu_paths) -> dict[str, Path]:
    """The closed loop's instances: ``plant`` and ``controller`` (the ARNN)."""
    return {"plant": fmu_paths["ManipulatorPlant"], "controller": fmu_paths["ARNNController"]}


def _signals(res):
    assert res.divergence is None, f"the master diverged: {res.divergence}"
    return res.time, dict(res.signals)


@pytest.fixture(scope="session")
def master_jacobi(loop_fmus):
    """The project's master, Jacobi order, with :data:`interop_setup.PARAMETERS`."""
    return _signals(master_jacobi_run(loop_fmus, PARAMETERS))


@pytest.fixture(scope="session")
def master_jacobi_default(loop_fmus):
    """The project's master, Jacobi order, default parameters."""
    return _signals(master_jacobi_run(loop_fmus, {}))


@pytest.fixture(scope="session")
def wine(tmp_path_factory):
    """The environment of a Wine prefix of this session, booted once for every test that runs a
    win64 binary and stopped at the end; skips when mingw-w64 (no win64 binaries) or Wine is
    missing."""
    from win64_build import MINGW_INSTALL, have_mingw
    from wine_driver import WINE_INSTALL, boot_wine, have_wine, stop_wine

    if not have_mingw():
        pytest.skip(f"mingw-w64 is not installed, so the FMUs ship no win64 binary: {MINGW_INSTALL}")
    if not have_wine():
        pytest.skip(f"Wine is not installed, so the win64 DLLs cannot be executed: {WINE_INSTALL}")
    env = boot_wine(tmp_path_factory.mktemp("wineprefix"))
    yield env
    stop_wine(env)


@pytest.fixture(scope="session")
def drivers(wine, tmp_path_factory):
    """``c/fmu_driver.c`` (FMI 2.0) built natively and for win64: ``(fmu_driver, fmu_driver.exe)``;
    skips with :func:`wine` when mingw-w64 or Wine is missing."""
    from wine_driver import build_driver

    return build_driver(tmp_path_factory.mktemp("driver"))


def _tool(load, name: str):
    """``load()``, or a skip that names the tool and says why it is missing."""
    try:
        return load()
    except ToolUnavailable as exc:
        pytest.skip(f"{name} is not available here: {exc}")


@pytest.fixture(scope="session")
def libcosim():
    return _tool(import_libcosim, "libcosim")


@pytest.fixture(scope="session")
def ecospy():
    return _tool(import_ecospy, "Ecos")


@pytest.fixture(scope="session")
def fmi_sim():
    """The fmi-sim executable (:mod:`fmi_sim_tool`)."""
    return _tool(fmi_sim_executable, "fmi-sim")
