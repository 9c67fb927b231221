"""Cross-compile an FMU's ``sources/`` into ``binaries/win64/<id>.dll`` with Debian's mingw-w64.

A test helper and the proposal for the packager (``fmu_src``, owned by the runtime engineer):
the same compilation units the FMU lists in ``<SourceFiles>``, compiled by
``x86_64-w64-mingw32-gcc`` (Debian package ``gcc-mingw-w64-x86-64``) with :data:`WIN64_CFLAGS`,
give a DLL that exports exactly the FMI 2.0 Co-Simulation functions and imports only
``KERNEL32.dll`` and ``msvcrt.dll`` (both part of every Windows installation).

Two flags differ from the Linux build, and why:

* ``-D__USE_MINGW_ANSI_STDIO=1``: the runtime formats messages with C99 ``%zu``; the old
  ``msvcrt.dll`` printf family does not know ``z``, mingw-w64's own C99 implementation
  (selected by this macro, linked statically) does.
* ``-Wno-format``: the runtime declares its loggers ``__attribute__((format(printf, ...)))``,
  which on a mingw target means the *Microsoft* format checker, so GCC flags every ``%zu`` even
  though the C99 printf is in use.  The clean fix is in the runtime (``format(gnu_printf, ...)``
  under ``__MINGW32__``); until then the format check is switched off for this target only.

No ``-fPIC`` (meaningless for PE) and no ``-fvisibility=hidden`` (a DLL exports only what is
marked ``__declspec(dllexport)``, which ``fmi2Functions.h`` does for the ``fmi2*`` functions on
``_WIN32``).  ``-static-libgcc`` keeps ``libgcc_s_seh-1.dll`` out.  The DLL is not run here
(no Windows, no Wine): the tests check its exports and imports only.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

#: The cross compiler (Debian: ``apt-get install gcc-mingw-w64-x86-64``).
MINGW_CC = "x86_64-w64-mingw32-gcc"
MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"

#: Flags of the win64 build (see the module notes for the two that differ from Linux).
WIN64_CFLAGS = (
    "-std=c99",
    "-O2",
    "-shared",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-Wno-format",
    "-static-libgcc",
    "-D__USE_MINGW_ANSI_STDIO=1",
)


class CrossCompileError(RuntimeError):
    """The mingw-w64 build failed; the message has the command and the compiler's output."""


def have_mingw() -> bool:
    """Whether the cross compiler and its objdump are installed."""
    return shutil.which(MINGW_CC) is not None and shutil.which(MINGW_OBJDUMP) is not None


def _sources(zf: zipfile.ZipFile) -> tuple[str, list[str]]:
    """Model identifier and the compilation units listed in ``modelDescription.xml``."""
    from xml.etree import ElementTree as ET

    root = ET.fromstring(zf.read("modelDescription.xml"))
    cs = root.find("CoSimulation")
    units = [f.get("name") for f in cs.iterfind("SourceFiles/File")]
    return cs.get("modelIdentifier"), units


def build_win64_dll(fmu: Path, out_dir: Path) -> Path:
    """Compile ``fmu``'s ``sources/`` into ``out_dir/<modelIdentifier>.dll``; return its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as zf, tempfile.TemporaryDirectory(prefix="win64-") as tmp:
        mid, units = _sources(zf)
        for name in zf.namelist():
            if name.startswith("sources/") and not name.endswith("/"):
                zf.extract(name, tmp)
        src = Path(tmp) / "sources"
        dll = out_dir / f"{mid}.dll"
        cmd = [MINGW_CC, *WIN64_CFLAGS, "-I", str(src), *[str(src / u) for u in units], "-o", str(dll), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise CrossCompileError(f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    return dll


def with_win64_binary(fmu: Path, dll: Path, out: Path) -> Path:
    """A copy of ``fmu`` at ``out`` with ``binaries/win64/<id>.dll`` added (the layout to ship)."""
    shutil.copyfile(fmu, out)
    with zipfile.ZipFile(out, "a", zipfile.ZIP_DEFLATED) as zf:
        zf.write(dll, f"binaries/win64/{dll.name}")
    return out


def _objdump(dll: Path) -> str:
    return subprocess.run([MINGW_OBJDUMP, "-p", str(dll)], capture_output=True, text=True, check=True).stdout


def dll_exports(dll: Path) -> set[str]:
    """Names in the DLL's export table (``objdump -p``, ``[Ordinal/Name Pointer] Table``)."""
    names, inside = set(), False
    for line in _objdump(dll).splitlines():
        if "[Ordinal/Name Pointer] Table" in line:
            inside = True
            continue
        if inside:
            if not line.strip():
                break
            names.add(line.split("]", 1)[1].strip())
    return names


def dll_imports(dll: Path) -> set[str]:
    """DLLs the DLL imports from (``objdump -p``, ``DLL Name:`` lines)."""
    return {line.split(":", 1)[1].strip() for line in _objdump(dll).splitlines() if "DLL Name:" in line}
