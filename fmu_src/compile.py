"""Compile an FMU's C sources into the shared library of ``binaries/linux64``."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from fmu_src.errors import BuildError

#: Flags of every build: C99, optimised, position independent, only the fmi2* functions
#: exported (everything else hidden), all warnings as errors, libgcc linked statically so the
#: binary needs only libc and libm.
CFLAGS = (
    "-std=c99",
    "-O2",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-static-libgcc",
)


def compiler() -> str:
    """The C compiler: ``$CC`` or ``gcc``."""
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found; install gcc or set CC to a C99 compiler")
    return cc


def compile_shared(sources: list[Path], include_dir: Path, output: Path,
                   extra_flags: tuple[str, ...] = ()) -> None:
    """``cc CFLAGS -I include_dir sources -o output -lm``; :class:`BuildError` with the
    compiler's output on failure."""
    output.parent.mkdir(parents=True, exist_ok=True)
    cmd = [compiler(), *CFLAGS, *extra_flags, "-I", str(include_dir),
           *[str(s) for s in sources], "-o", str(output), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(
            f"compiling {output.name} failed (exit {proc.returncode}):\n{' '.join(cmd)}\n"
            f"{proc.stdout}{proc.stderr}"
        )
