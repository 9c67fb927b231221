"""The shared library itself: exported symbols, linked libraries, leaks, rebuild from sources/."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from fmu_src import build_fmu
from fmu_src.fmi_headers import headers_dir
from fmu_src.package import fmu_guid
from runtime_harness import unzip
from runtime_toy import toy_spec

from tests.fmi2_standard import FMI2_FUNCTIONS


def binary(unzipdir: Path) -> Path:
    (so,) = (unzipdir / "binaries" / "linux64").glob("*.so")
    return so


def dynamic_symbols(so: Path) -> set[str]:
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                         check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def test_only_fmi2_functions_exported(toy_dir):
    assert dynamic_symbols(binary(toy_dir)) == FMI2_FUNCTIONS


def test_links_only_libc_and_libm(toy_dir):
    out = subprocess.run(["readelf", "-d", str(binary(toy_dir))], capture_output=True, text=True,
                         check=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in out.splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"}


def test_toy_fmu_validates(toy_fmu, other_toy_fmu):
    assert validate_fmu(str(toy_fmu)) == []
    assert validate_fmu(str(other_toy_fmu)) == []


def test_sources_listed_and_present(toy_dir):
    md = read_model_description(str(toy_dir))
    files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    # the version-neutral core (fmu_runtime.c, fmu_state.c, fmu_operations.c), the FMI 2.0 entry
    # points, the model
    assert set(files) == {"fmu_runtime.c", "fmu_state.c", "fmu_operations.c", "fmi2_functions.c",
                          "ToyDuffing_model.c"}
    present = {p.name for p in (toy_dir / "sources").iterdir()}
    assert set(files) | {"ToyDuffing_casadi.c", "fmu_runtime.h", "fmu_entries.h", "fmi2Functions.h",
                         "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"} == present


def test_rebuild_skipped_for_same_spec_and_forced(tmp_path):
    first = build_fmu(toy_spec(), tmp_path)
    stamp = first.stat().st_mtime_ns
    again = build_fmu(toy_spec(), tmp_path)
    assert again == first and again.stat().st_mtime_ns == stamp
    guid = fmu_guid(first)
    changed = toy_spec()
    import dataclasses

    changed = dataclasses.replace(changed, default_max_internal_step=5e-4)
    rebuilt = build_fmu(changed, tmp_path)
    assert fmu_guid(rebuilt) != guid
    assert not list(tmp_path.glob(".*part"))  # the atomic write left nothing behind


def test_fmpy_compile_from_sources_gives_a_working_fmu(toy_fmu, tmp_path):
    """Rebuild the binary with FMPy's CMake route from sources/ alone (the runtime folder is
    not reachable), and compare the simulation with the packaged binary."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake not installed: fmpy compile needs it (apt-get install cmake)")
    from fmpy.build import build_platform_binary
    from fmpy.util import create_zip_archive

    unzipdir = tmp_path / "unzipped"
    unzip(toy_fmu, unzipdir)
    (binary(unzipdir)).unlink()
    (tmp_path / "cmake-build").mkdir()
    build_platform_binary(unzipdir, build_dir=tmp_path / "cmake-build")
    rebuilt = tmp_path / "Rebuilt.fmu"
    create_zip_archive(str(rebuilt), str(unzipdir))
    assert dynamic_symbols(binary(unzipdir)) == FMI2_FUNCTIONS  # hidden even without -fvisibility
    kwargs = dict(stop_time=2.0, output_interval=1e-2, output=["pos", "force", "energy"],
                  start_values={"c": 0.7})
    a = simulate_fmu(str(toy_fmu), **kwargs)
    b = simulate_fmu(str(rebuilt), **kwargs)
    for name in ("pos", "force", "energy"):
        np.testing.assert_allclose(b[name], a[name], rtol=1e-12, atol=1e-14)


def test_two_fmus_of_the_same_runtime_in_one_process(toy_fmu, other_toy_fmu):
    kwargs = dict(stop_time=1.0, output_interval=1e-2, output=["pos"])
    a = simulate_fmu(str(toy_fmu), **kwargs)
    b = simulate_fmu(str(other_toy_fmu), **kwargs)
    np.testing.assert_array_equal(a["pos"], b["pos"])
    with zipfile.ZipFile(other_toy_fmu) as zf:
        assert "binaries/linux64/ToyDuffingTwin.so" in zf.namelist()


def test_fmi_headers_come_from_fmpy():
    """The standard's headers are not kept in the repository: the installed fmpy ships them."""
    import fmpy

    folder = headers_dir()
    assert folder == Path(fmpy.__file__).parent / "c-code"
    assert not list((Path(__file__).resolve().parents[2] / "fmu_src").rglob("fmi2Functions.h"))
