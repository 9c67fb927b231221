"""Inspect the ``binaries/win64/<id>.dll`` that the packager ships (``fmu_src.compile``, built with
Debian's mingw-w64 ``x86_64-w64-mingw32-gcc`` from the FMU's own ``sources/``).

Here the tests read its export and import tables with ``x86_64-w64-mingw32-objdump -p``; it is
run under Wine by :mod:`wine_driver`.  Exports must be exactly the FMI 2.0 Co-Simulation functions
(a DLL exports only what is ``__declspec(dllexport)``, which ``fmi2Functions.h`` sets for the
``fmi2*`` functions on ``_WIN32``); imports only ``KERNEL32.dll`` and ``msvcrt.dll``, both part of
every Windows installation (``-static-libgcc`` keeps ``libgcc_s_seh-1.dll`` out, and
``-D__USE_MINGW_ANSI_STDIO=1`` links mingw-w64's C99 printf statically).
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

#: The cross compiler the packager uses, and the objdump that reads PE tables.
MINGW_CC = "x86_64-w64-mingw32-gcc"
MINGW_OBJDUMP = "x86_64-w64-mingw32-objdump"
#: What to install when they are missing (Debian package names).
MINGW_INSTALL = "apt-get install gcc-mingw-w64-x86-64 binutils-mingw-w64-x86-64"


def have_mingw() -> bool:
    """Whether the cross compiler and its objdump are installed."""
    return shutil.which(MINGW_CC) is not None and shutil.which(MINGW_OBJDUMP) is not None


def shipped_dll(fmu: Path, out_dir: Path) -> Path:
    """Extract ``binaries/win64/<modelIdentifier>.dll`` of ``fmu`` into ``out_dir``; KeyError if the
    FMU has none."""
    from xml.etree import ElementTree as ET

    with zipfile.ZipFile(fmu) as zf:
        mid = ET.fromstring(zf.read("modelDescription.xml")).find("CoSimulation").get("modelIdentifier")
        name = f"binaries/win64/{mid}.dll"
        zf.getinfo(name)
        zf.extract(name, out_dir)
    return out_dir / name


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


def pe_machine(dll: Path) -> str:
    """The ``file format`` objdump reports (``pei-x86-64`` for a win64 DLL)."""
    for line in _objdump(dll).splitlines():
        if "file format" in line:
            return line.rsplit("file format", 1)[1].strip()
    return ""
