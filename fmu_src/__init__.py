"""fmu_src: the generic FMI 2.0 Co-Simulation runtime (C, in ``c/``) and the packager.

The same runtime and spec also give FMI 3.0 Co-Simulation FMUs (``build_fmu(spec, out_dir,
fmi_version=3)``: array variables, a structural parameter ``n``, directional and adjoint
derivatives, no event mode, early return, intermediate update or clocks; see
:mod:`fmu_src.fmi3`).  FMI 2.0 stays the default.

Public API: :class:`~fmu_src.spec.ModelSpec` and :class:`~fmu_src.spec.Variable` (the contract a
model fills in) and :func:`~fmu_src.package.build_fmu` (spec → ``.fmu``).  They are imported on first use, so that
``import cosim.commands.build`` (``arnn-cosim --help``) does not import CasADi.
"""

from __future__ import annotations

import importlib

__all__ = ["ModelSpec", "Variable", "build_fmu"]

_HOME = {"ModelSpec": "fmu_src.spec", "Variable": "fmu_src.spec", "build_fmu": "fmu_src.package"}


def __getattr__(name: str):
    if name in _HOME:
        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module 'fmu_src' has no attribute {name!r}")
