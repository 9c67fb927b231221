"""Import the third-party FMI masters the interop tests drive (libcosim, Ecos), or say why not.

Both come from PyPI wheels that download nothing at build or run time:

* ``libcosimpy`` (Open Simulation Platform's libcosim C API, ``libcosimc.so``, self-contained);
* ``ecospy`` (Ecos, ``ecospy/binaries/libecosc.so``), whose library is linked against
  ``libtbb.so.12`` (Intel oneTBB) without an RPATH.  The ``tbb`` wheel installs that library into
  the environment's ``lib/`` folder (``<venv>/lib/libtbb.so.12``), which is not on the dynamic
  loader's search path, so ``import ecospy`` fails with ``OSError: libtbb.so.12: cannot open
  shared object file``.  :func:`preload_tbb` finds the file through the ``tbb`` distribution's
  installed file list (``importlib.metadata``, no guessing of folders) and loads it with
  ``RTLD_GLOBAL`` before ``ecospy`` is imported; the loader then satisfies ``libecosc.so``'s
  ``NEEDED libtbb.so.12`` with the already loaded library (it matches by soname).  This works in
  any virtual environment and needs no ``LD_LIBRARY_PATH`` set before Python starts.
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.metadata
from pathlib import Path
from types import ModuleType


class ToolUnavailable(RuntimeError):
    """A third-party tool cannot be imported here; the message says why and how to install it."""


def tbb_library() -> Path:
    """Path of ``libtbb.so.12`` as installed by the ``tbb`` wheel.

    Raises
    ------
    ToolUnavailable
        The ``tbb`` distribution is not installed or ships no ``libtbb.so.12``.
    """
    try:
        dist = importlib.metadata.distribution("tbb")
    except importlib.metadata.PackageNotFoundError:
        raise ToolUnavailable("the 'tbb' wheel is not installed (Ecos needs libtbb.so.12): "
                              "pip install tbb") from None
    for f in dist.files or ():
        if Path(str(f)).name == "libtbb.so.12":
            path = Path(dist.locate_file(f)).resolve()
            if path.exists():
                return path
    raise ToolUnavailable(f"the 'tbb' wheel {dist.version} is installed but ships no libtbb.so.12 "
                          "(Ecos needs oneTBB's soname 12: pip install 'tbb>=2021,<2024')")


_preloaded: list[ctypes.CDLL] = []  # keep the handle alive for the process


def preload_tbb() -> Path:
    """Load ``libtbb.so.12`` process-wide (``RTLD_GLOBAL``) so ``libecosc.so`` can link to it."""
    path = tbb_library()
    if not _preloaded:
        try:
            _preloaded.append(ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL))
        except OSError as exc:
            raise ToolUnavailable(f"loading {path} failed: {exc}") from exc
    return path


def import_ecospy() -> ModuleType:
    """``ecospy``, after :func:`preload_tbb`; :class:`ToolUnavailable` if it cannot be imported."""
    try:
        importlib.metadata.distribution("ecospy")
    except importlib.metadata.PackageNotFoundError:
        raise ToolUnavailable("ecospy (Ecos) is not installed: pip install ecospy tbb") from None
    preload_tbb()
    try:
        return importlib.import_module("ecospy")
    except OSError as exc:
        raise ToolUnavailable(f"ecospy is installed but its library does not load: {exc}") from exc


def import_libcosim() -> ModuleType:
    """``libcosimpy.CosimExecution``; :class:`ToolUnavailable` if it cannot be imported."""
    try:
        importlib.metadata.distribution("libcosimpy")
    except importlib.metadata.PackageNotFoundError:
        raise ToolUnavailable("libcosimpy (libcosim) is not installed: pip install libcosimpy") from None
    try:
        return importlib.import_module("libcosimpy.CosimExecution")
    except OSError as exc:
        raise ToolUnavailable(f"libcosimpy is installed but libcosimc does not load: {exc}") from exc
