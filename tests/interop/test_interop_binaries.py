"""Binary hygiene of every shipped FMU, its rebuild from ``sources/``, and a win64 build.

* Exports: exactly the FMI 2.0 common and Co-Simulation functions (``nm -D --defined-only``), so
  two FMUs of this runtime never clash in one process.
* Links: only ``libc.so.6`` and ``libm.so.6`` (``readelf -d``, NEEDED).
* glibc: the newest symbol version each binary needs (``objdump -T``).  With gcc 12 on glibc
  2.36 the packager's build needs GLIBC_2.14 (``memcpy``) and, where the model calls ``exp``
  (the RBF controllers), GLIBC_2.29 (glibc 2.29 gave ``exp``, ``log``, ``pow`` new versions).
  :data:`GLIBC_COMPAT_HEADER` binds those to their GLIBC_2.2.5 versions (the same code, plus
  the old errno wrapper) and brings every FMU down to GLIBC_2.2.5, any x86-64 glibc; the test
  shows the result is bit for bit the same.  Adopting it is a one-line packager change
  (``-include`` it, or put it at the top of ``fmu_runtime.h``), proposed to the runtime engineer.
* Rebuild: ``python -m fmpy compile`` (CMake, Release) on a copy whose ``binaries/`` were
  removed rebuilds each FMU from its own ``sources/``; the rebuilt binary is as clean and
  computes the same bits as the shipped one (gcc -O2 and -O3 agree here: neither contracts to
  FMA or reassociates on x86-64 without ``-ffast-math``).
* win64: the packager ships ``binaries/win64/<id>.dll``, cross-compiled from the same sources
  with Debian's mingw-w64 when it is installed; :mod:`win64_build` reads the DLL's export and
  import tables.  Without mingw-w64 these tests skip, naming the packages to install.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from interop_setup import H_ALONE, N_ALONE, SPECS
from jacobi_reference import run_jacobi
from win64_build import MINGW_INSTALL, dll_exports, dll_imports, have_mingw, pe_machine, shipped_dll

#: FMI 2.0.x common functions (section 2.1) and Co-Simulation functions (section 4.2).
FMI2_CS_FUNCTIONS = frozenset({
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus",
    "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus", "fmi2GetStringStatus",
})
#: The newest glibc symbol version a shipped binary may need today (see the module notes).
GLIBC_CEILING = (2, 29)
#: The libm functions that glibc 2.29 re-versioned; only these may need more than GLIBC_2.14.
REVERSIONED_229 = frozenset({"exp", "exp2", "log", "log2", "pow"})
#: Binds the re-versioned symbols and memcpy to GLIBC_2.2.5 (x86-64 glibc's first version).
GLIBC_COMPAT_HEADER = """\
#if defined(__linux__) && defined(__x86_64__) && defined(__GNUC__)
__asm__(".symver exp,exp@GLIBC_2.2.5");
__asm__(".symver exp2,exp2@GLIBC_2.2.5");
__asm__(".symver log,log@GLIBC_2.2.5");
__asm__(".symver log2,log2@GLIBC_2.2.5");
__asm__(".symver pow,pow@GLIBC_2.2.5");
__asm__(".symver memcpy,memcpy@GLIBC_2.2.5");
#endif
"""


def binary_of(unzipdir: Path) -> Path:
    (so,) = (unzipdir / "binaries" / "linux64").glob("*.so")
    return so


def exported(so: Path) -> set[str]:
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


def needed(so: Path) -> set[str]:
    out = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    return {line.split("[")[1].rstrip("]") for line in out.splitlines() if "(NEEDED)" in line}


def glibc_symbols(so: Path) -> dict[str, tuple[int, ...]]:
    """Undefined dynamic symbol -> the GLIBC version it is bound to (``objdump -T``)."""
    out = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True, check=True).stdout
    found = {}
    for line in out.splitlines():
        m = re.search(r"\(?GLIBC_([0-9.]+)\)?\s+(\S+)$", line)
        if m and "*UND*" in line:
            found[m.group(2)] = tuple(int(x) for x in m.group(1).split("."))
    return found


def unzip(fmu: Path, where: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(where)
    return where


def alone_run(fmu: Path) -> dict[str, np.ndarray]:
    """Every output and local variable of ``fmu`` run alone (inputs at their start values)."""
    from fmpy import read_model_description

    names = [f"fmu.{v.name}" for v in read_model_description(str(fmu)).modelVariables
             if v.causality in ("output", "local")]
    return run_jacobi({"fmu": fmu}, [], H_ALONE, N_ALONE, names)[1]


def assert_bitwise_equal(a: dict, b: dict, what: str) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), f"{what}: {k} differs by {np.max(np.abs(a[k] - b[k])):.3g}"


@pytest.fixture(scope="session")
def unpacked(fmu_paths, tmp_path_factory) -> dict[str, Path]:
    return {ident: unzip(p, tmp_path_factory.mktemp(f"unpacked_{ident}")) for ident, p in fmu_paths.items()}


# --------------------------------------------------------------------------- the shipped binaries

@pytest.mark.parametrize("ident", SPECS)
def test_exports_only_fmi2_functions(unpacked, ident):
    assert exported(binary_of(unpacked[ident])) == FMI2_CS_FUNCTIONS


@pytest.mark.parametrize("ident", SPECS)
def test_links_only_libc_and_libm(unpacked, ident):
    assert needed(binary_of(unpacked[ident])) == {"libc.so.6", "libm.so.6"}


@pytest.mark.parametrize("ident", SPECS)
def test_newest_glibc_version(unpacked, ident):
    symbols = glibc_symbols(binary_of(unpacked[ident]))
    assert symbols, "objdump found no GLIBC-versioned symbol: the parsing is broken"
    newest = max(symbols.values())
    assert newest <= GLIBC_CEILING, f"{ident} needs GLIBC_{'.'.join(map(str, newest))}"
    late = {s for s, v in symbols.items() if v > (2, 14)}
    assert late <= REVERSIONED_229, f"{ident}: {sorted(late)} need more than GLIBC_2.14"


def test_compat_header_brings_glibc_down_to_2_2_5_with_the_same_bits(fmu_paths, tmp_path):
    # RBFNNController calls exp (GLIBC_2.29 as built by the packager); rebuilt with the packager's
    # own compiler and flags plus the header, it needs only GLIBC_2.2.5 and computes the same bits.
    from fmu_src.compile import CFLAGS, compiler

    fmu = fmu_paths["RBFNNController"]
    work = unzip(fmu, tmp_path / "rbfnn")
    so = binary_of(work)
    assert max(glibc_symbols(so).values()) == (2, 29), "the shipped RBFNN no longer needs 2.29: update the notes"
    header = tmp_path / "glibc_compat.h"
    header.write_text(GLIBC_COMPAT_HEADER)
    src = work / "sources"
    units = ["fmu_runtime.c", "fmi2_functions.c", "RBFNNController_model.c"]
    so.unlink()
    subprocess.run([compiler(), *CFLAGS, "-include", str(header), "-I", str(src),
                    *[str(src / u) for u in units], "-o", str(so), "-lm"], check=True)
    assert set(glibc_symbols(so).values()) == {(2, 2, 5)}
    assert exported(so) == FMI2_CS_FUNCTIONS
    rebuilt = tmp_path / "RBFNNController.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", work)
    rebuilt.with_suffix(".zip").rename(rebuilt)
    assert_bitwise_equal(alone_run(rebuilt), alone_run(fmu), "RBFNN with GLIBC_2.2.5 symbols")


# --------------------------------------------------------------------------- fmpy compile

@pytest.mark.slow
@pytest.mark.parametrize("ident", SPECS)
def test_fmpy_compile_rebuilds_from_sources(fmu_paths, ident, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: fmpy compile needs it (apt-get install cmake)")
    fmu = tmp_path / f"{ident}.fmu"
    with zipfile.ZipFile(fmu_paths[ident]) as src, zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    proc = subprocess.run([sys.executable, "-m", "fmpy", "compile", str(fmu)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    so = binary_of(unzip(fmu, tmp_path / "rebuilt"))
    assert exported(so) == FMI2_CS_FUNCTIONS
    assert needed(so) <= {"libc.so.6", "libm.so.6"}
    assert_bitwise_equal(alone_run(fmu), alone_run(fmu_paths[ident]), f"{ident} rebuilt by fmpy compile")


# --------------------------------------------------------------------------- win64

@pytest.fixture(scope="session")
def win64_dlls(fmu_paths, tmp_path_factory) -> dict[str, Path]:
    if not have_mingw():
        pytest.skip(f"mingw-w64 is not installed, so the FMUs ship no win64 binary: {MINGW_INSTALL}")
    out = tmp_path_factory.mktemp("win64")
    return {ident: shipped_dll(p, out / ident) for ident, p in fmu_paths.items()}


@pytest.mark.parametrize("ident", SPECS)
def test_win64_dll_shipped_exports_only_fmi2_functions(win64_dlls, ident):
    dll = win64_dlls[ident]
    assert dll.name == f"{ident}.dll"
    assert pe_machine(dll) == "pei-x86-64"
    assert dll_exports(dll) == FMI2_CS_FUNCTIONS


@pytest.mark.parametrize("ident", SPECS)
def test_win64_dll_imports_only_kernel32_and_msvcrt(win64_dlls, ident):
    assert dll_imports(win64_dlls[ident]) == {"KERNEL32.dll", "msvcrt.dll"}


@pytest.mark.parametrize("ident", SPECS)
def test_fmu_with_both_platforms_validates(fmu_paths, win64_dlls, ident):
    from fmpy import supported_platforms
    from fmpy.validation import validate_fmu

    assert {"linux64", "win64"} <= set(supported_platforms(str(fmu_paths[ident])))
    assert validate_fmu(str(fmu_paths[ident])) == []
