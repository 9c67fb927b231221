"""Binary hygiene of every shipped FMU, its rebuild from ``sources/``, and a win64 build.

* Exports: exactly the FMI 2.0 common and Co-Simulation functions (``nm -D --defined-only``), so
  two FMUs of this runtime never clash in one process.
* Links: only ``libc.so.6`` and ``libm.so.6`` (``readelf -d``, NEEDED).
* glibc: the newest symbol version each binary needs (``objdump -T``).  gcc 12 on glibc 2.36
  would bind ``memcpy`` to GLIBC_2.14 and, where the model calls ``exp`` (the RBF controllers),
  ``exp`` to GLIBC_2.29 (glibc 2.29 gave ``exp``, ``log``, ``pow`` new versions);
  ``fmu_runtime.h`` binds them to their GLIBC_2.2.5 versions (``.symver``, under
  ``FMU_GLIBC_COMPAT``, which the packager defines), so every shipped binary needs GLIBC_2.2.5
  only and loads on any x86-64 glibc.  (Opt-in: ``fmpy compile`` does not link libm, and a
  versioned ``exp`` must be resolved at link time; its rebuild binds the current versions.)  Two checks that this changes no bit:
  ``exp@GLIBC_2.2.5`` and ``exp@GLIBC_2.29`` of this machine's libm (``dlvsym``) agree bit for
  bit over 400,000 arguments, and the RBF controllers rebuilt without ``-DFMU_GLIBC_COMPAT``
  (newest versions) compute every output bit for bit as the shipped ones.  (The co-simulation's
  bit-for-bit tests against the monolithic CasADi reference, ``tests/cosim``, run on top.)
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

from tests.fmi2_standard import FMI2_FUNCTIONS
#: The newest glibc symbol version a shipped binary may need (fmu_runtime.h binds the
#: re-versioned functions to x86-64 glibc's first version).
GLIBC_CEILING = (2, 2, 5)
#: What the binaries would need without that binding (no -DFMU_GLIBC_COMPAT): exp@GLIBC_2.29.
GLIBC_NEWEST_WITHOUT_COMPAT = {"RBFNNController": (2, 29), "ARNNController": (2, 29)}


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
    assert exported(binary_of(unpacked[ident])) == FMI2_FUNCTIONS


@pytest.mark.parametrize("ident", SPECS)
def test_links_only_libc_and_libm(unpacked, ident):
    assert needed(binary_of(unpacked[ident])) == {"libc.so.6", "libm.so.6"}


@pytest.mark.parametrize("ident", SPECS)
def test_newest_glibc_version(unpacked, ident):
    symbols = glibc_symbols(binary_of(unpacked[ident]))
    assert symbols, "objdump found no GLIBC-versioned symbol: the parsing is broken"
    newest = max(symbols.values())
    assert newest <= GLIBC_CEILING, f"{ident} needs GLIBC_{'.'.join(map(str, newest))}: {symbols}"


def test_old_and_new_exp_of_this_libm_agree_bit_for_bit(rng):
    import ctypes
    import ctypes.util

    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    libm = ctypes.CDLL(ctypes.util.find_library("m"))
    libc.dlvsym.restype = ctypes.c_void_p
    libc.dlvsym.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_char_p]
    fn = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double)
    old = libc.dlvsym(libm._handle, b"exp", b"GLIBC_2.2.5")
    new = libc.dlvsym(libm._handle, b"exp", b"GLIBC_2.29")
    if old is None or new is None:
        pytest.skip("this libm has no exp@GLIBC_2.2.5 and exp@GLIBC_2.29 (not x86-64 glibc >= 2.29)")
    assert old != new, "both versions resolve to one address: nothing to compare"
    exp_old, exp_new = fn(old), fn(new)
    # the RBF arguments -||x - c||^2 / b^2 are <= 0; also the whole finite range and the edges
    xs = np.concatenate([-rng.exponential(5.0, 300_000), rng.uniform(-745.2, 709.8, 100_000),
                         [0.0, -0.0, 1e-300, -1e-300, 709.78, -745.13, 1.0, -1.0]])
    a = np.fromiter((exp_old(x) for x in xs), float, len(xs))
    b = np.fromiter((exp_new(x) for x in xs), float, len(xs))
    assert np.array_equal(a.view(np.int64), b.view(np.int64))


@pytest.mark.parametrize("ident", sorted(GLIBC_NEWEST_WITHOUT_COMPAT))
def test_newest_symbol_versions_give_the_same_bits(fmu_paths, ident, tmp_path):
    # Rebuilt with the packager's own compiler and flags except the .symver binding, the
    # binary needs GLIBC_2.29 (exp) and computes every output and local bit for bit as shipped.
    from fmu_src.compile import CFLAGS, compiler

    fmu = fmu_paths[ident]
    work = unzip(fmu, tmp_path / ident)
    so = binary_of(work)
    assert max(glibc_symbols(so).values()) <= GLIBC_CEILING
    src = work / "sources"
    from fmpy import read_model_description

    units = read_model_description(str(work)).buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert "fmi2_functions.c" in units and f"{ident}_model.c" in units
    so.unlink()
    flags = [f for f in CFLAGS if f != "-DFMU_GLIBC_COMPAT"]
    assert len(flags) == len(CFLAGS) - 1
    subprocess.run([compiler(), *flags, "-I", str(src),
                    *[str(src / u) for u in units], "-o", str(so), "-lm"], check=True)
    assert max(glibc_symbols(so).values()) == GLIBC_NEWEST_WITHOUT_COMPAT[ident]
    assert exported(so) == FMI2_FUNCTIONS
    rebuilt = tmp_path / f"{ident}.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", work)
    rebuilt.with_suffix(".zip").rename(rebuilt)
    assert_bitwise_equal(alone_run(rebuilt), alone_run(fmu), f"{ident} with the newest glibc symbols")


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
    assert exported(so) == FMI2_FUNCTIONS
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
    assert dll_exports(dll) == FMI2_FUNCTIONS


@pytest.mark.parametrize("ident", SPECS)
def test_win64_dll_imports_only_kernel32_and_msvcrt(win64_dlls, ident):
    assert dll_imports(win64_dlls[ident]) == {"KERNEL32.dll", "msvcrt.dll"}


@pytest.mark.parametrize("ident", SPECS)
def test_fmu_with_both_platforms_validates(fmu_paths, win64_dlls, ident):
    from fmpy import supported_platforms
    from fmpy.validation import validate_fmu

    assert {"linux64", "win64"} <= set(supported_platforms(str(fmu_paths[ident])))
    assert validate_fmu(str(fmu_paths[ident])) == []
