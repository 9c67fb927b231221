"""Compile an FMU's C sources into its shared libraries: ``binaries/linux64/<id>.so`` with the
host C compiler and, when Debian's mingw-w64 cross compiler is installed, ``binaries/win64/<id>.dll``
from the same compilation units."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from fmu_src.errors import BuildError

#: Flags of every build: C99, optimised, position independent, only the fmi2* functions
#: exported (everything else hidden), all warnings as errors, libgcc linked statically so the
#: binary needs only libc and libm, and the glibc symbols bound to GLIBC_2.2.5
#: (``FMU_GLIBC_COMPAT``, see ``c/fmu_runtime.h``) so the binary loads on any x86-64 glibc.
#: ``-flto``: the runtime, the FMI layer and the model glue are separate compilation units; link-time
#: optimisation inlines across them (the model's generated step into the runtime's integration,
#: the glue's argument arrays away, the model's sizes as constants).  It changes no floating-point
#: operation: C99 mode contracts nothing (``-ffp-contract=off``) and x86-64 SSE2 rounds every
#: operation to double, inlined or not.  ``-flto-partition=one``: the link-time code in one
#: partition with the top-level ``.symver`` directives of ``fmu_runtime.h``; split into partitions,
#: a partition without them binds ``exp`` to its newest version (GLIBC_2.29), and the binary no
#: longer loads on an older glibc (``tests/interop/test_interop_binaries.py``).
CFLAGS = (
    "-std=c99",
    "-O3",
    "-flto",
    "-flto-partition=one",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-static-libgcc",
    "-DFMU_GLIBC_COMPAT",
)

#: The win64 cross compiler (Debian: ``apt-get install gcc-mingw-w64-x86-64``).
WIN64_CC = "x86_64-w64-mingw32-gcc"

#: Flags of the win64 build.  No ``-fPIC`` (meaningless for PE) and no ``-fvisibility=hidden``:
#: a DLL exports only what is marked ``__declspec(dllexport)``, which ``fmi2Functions.h`` does for
#: the ``fmi2*`` functions on ``_WIN32``.  ``-static-libgcc`` keeps ``libgcc_s_seh-1.dll`` out, so
#: the DLL imports only ``KERNEL32.dll`` and ``msvcrt.dll``.  ``-D__USE_MINGW_ANSI_STDIO=1``
#: selects mingw-w64's own C99 printf family (linked statically): the runtime's messages use
#: ``%zu``, which the old ``msvcrt.dll`` printf does not know; the runtime declares its loggers
#: ``format(gnu_printf, ...)`` on mingw so ``-Wall -Werror`` checks them against that printf.
WIN64_CFLAGS = (
    "-std=c99",
    "-O2",
    "-shared",
    "-Wall",
    "-Wextra",
    "-Werror",
    "-static-libgcc",
    "-D__USE_MINGW_ANSI_STDIO=1",
)


def compiler() -> str:
    """The C compiler: ``$CC`` or ``gcc``."""
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found; install gcc or set CC to a C99 compiler")
    return cc


def win64_compiler() -> str | None:
    """Path of :data:`WIN64_CC`, or None if it is not installed (then no win64 binary is built)."""
    return shutil.which(WIN64_CC)


def _run(cmd: list[str], output: Path) -> None:
    output.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(
            f"compiling {output.name} failed (exit {proc.returncode}):\n{' '.join(cmd)}\n"
            f"{proc.stdout}{proc.stderr}"
        )


def compile_shared(sources: list[Path], include_dir: Path, output: Path,
                   extra_flags: tuple[str, ...] = ()) -> None:
    """``cc CFLAGS -I include_dir sources -o output -lm``; :class:`~fmu_src.errors.BuildError` with the
    compiler's output on failure."""
    _run([compiler(), *CFLAGS, *extra_flags, "-I", str(include_dir),
          *[str(s) for s in sources], "-o", str(output), "-lm"], output)


def compile_win64(sources: list[Path], include_dir: Path, output: Path) -> None:
    """``x86_64-w64-mingw32-gcc WIN64_CFLAGS -I include_dir sources -o output.dll -lm``;
    :class:`~fmu_src.errors.BuildError` if the cross compiler is missing or fails."""
    cc = win64_compiler()
    if cc is None:
        raise BuildError(f"the win64 cross compiler {WIN64_CC} is not installed "
                         "(apt-get install gcc-mingw-w64-x86-64)")
    _run([cc, *WIN64_CFLAGS, "-I", str(include_dir), *[str(s) for s in sources],
          "-o", str(output), "-lm"], output)
