"""Compile ``loop.c`` into a shared library at first use and load it with ctypes.

The library is cached in :func:`cache_dir` under a name keyed by the SHA-256
of the C source, the compiler and the flags, so an edited ``loop.c`` or a
different compiler gives a new file and a stale one is never loaded.  Nothing
is written into the source tree.

Flags: ``-O2 -fPIC -shared -std=c99 -ffp-contract=off``.  ``-ffp-contract=off``
forbids fused multiply-adds, so ``t0 + k h`` rounds as in Python on every
target (bit-for-bit equality with :func:`cosim.master.stepper.advance`).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from cosim.master.fastloop.errors import FastLoopUnavailable

#: The C source of the loop.
SOURCE = Path(__file__).with_name("loop.c")
#: Compiler flags (see the module docstring).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror")
#: Environment variable overriding :func:`cache_dir`.
CACHE_ENV = "ARNN_COSIM_FASTLOOP_DIR"


def cache_dir() -> Path:
    """Where the compiled library lives: ``$ARNN_COSIM_FASTLOOP_DIR``, else
    ``$XDG_CACHE_HOME/arnn-cosim/fastloop`` (default ``~/.cache/arnn-cosim/fastloop``); when that
    cannot be created or written (a read-only home), ``<tempdir>/arnn-cosim-fastloop-<uid>``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    preferred = Path(base) / "arnn-cosim" / "fastloop"
    try:
        preferred.mkdir(parents=True, exist_ok=True)
        if os.access(preferred, os.W_OK):
            return preferred
    except OSError:
        pass
    return Path(tempfile.gettempdir()) / f"arnn-cosim-fastloop-{os.getuid()}"


def compiler() -> str:
    """``$CC`` or ``gcc``, resolved on ``PATH``; :class:`~cosim.master.fastloop.errors.FastLoopUnavailable` if absent."""
    cc = os.environ.get("CC", "gcc")
    path = shutil.which(cc)
    if path is None:
        raise FastLoopUnavailable(
            f"C compiler {cc!r} not found, so the compiled co-simulation loop cannot be built; "
            "install gcc (or set CC) to get it, the Python loop is used meanwhile"
        )
    return path


def library_path() -> Path:
    """The cached library's path for the current source, compiler and flags."""
    cc = compiler()
    key = hashlib.sha256(SOURCE.read_bytes() + "\0".join((cc, *CFLAGS)).encode()).hexdigest()[:16]
    return cache_dir() / f"libcosim_fastloop_{key}.so"


def build() -> Path:
    """Compile the library unless the cached one exists; return its path.

    The compiler writes to a temporary file in the cache folder that is then
    renamed, so two processes building at once never load a half-written file.
    """
    out = library_path()
    if out.exists():
        return out
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
    except OSError as e:
        raise FastLoopUnavailable(
            f"cannot write the compiled co-simulation loop into {out.parent} ({e}); "
            f"set {CACHE_ENV} to a writable folder"
        ) from e
    os.close(fd)
    cmd = [compiler(), *CFLAGS, str(SOURCE), "-o", tmp, "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FastLoopUnavailable(
                f"compiling the co-simulation fast loop failed (exit {proc.returncode}):\n"
                f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}"
            )
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


@functools.lru_cache(maxsize=None)
def library() -> ctypes.CDLL:
    """The loaded library (built at the first call of the process)."""
    path = build()
    try:
        return ctypes.CDLL(str(path))
    except OSError as e:
        raise FastLoopUnavailable(f"loading the co-simulation fast loop {path} failed: {e}") from e
