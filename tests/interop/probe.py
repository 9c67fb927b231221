"""Wrap an FMU so that every master's calls to it are recorded (see ``c/fmi2_probe.c``).

:func:`probe_fmu` copies an FMU, renames its binary to ``<id>_real.so`` and puts the compiled
probe in its place; :func:`read_calls` parses the lines the probe appended to the file named by
``FMI2_PROBE_LOG``.  The interop tests use it to state, from what the FMU actually received,
how each master passes time, the stop time and the resource location.
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

PROBE_C = Path(__file__).parent / "c" / "fmi2_probe.c"


def probe_fmu(fmu: Path, out: Path, work: Path) -> Path:
    """``out``: a copy of ``fmu`` whose ``binaries/linux64/<id>.so`` records its calls."""
    from fmpy import read_model_description

    mid = read_model_description(str(fmu)).coSimulation.modelIdentifier
    work.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(work)
    binaries = work / "binaries" / "linux64"
    (binaries / f"{mid}.so").rename(binaries / f"{mid}_real.so")
    subprocess.run(["gcc", "-std=c99", "-O1", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror",
                    f'-DPROBE_REAL="{mid}_real.so"', "-I", str(work / "sources"), str(PROBE_C),
                    "-o", str(binaries / f"{mid}.so"), "-ldl"], check=True, capture_output=True)
    if out.exists():
        out.unlink()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(work.rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(work).as_posix())
    shutil.rmtree(work)
    return out


def read_calls(log: Path) -> list[tuple[str, dict[str, str]]]:
    """``[(function, {argument: text}), ...]`` in call order."""
    calls = []
    for line in log.read_text().splitlines():
        name, *args = line.split(" ")
        calls.append((name, dict(a.split("=", 1) for a in args)))
    return calls
