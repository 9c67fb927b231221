"""fmu_src: the generic FMI 2.0 and 3.0 runtime (C, in ``c/``; Co-Simulation, and Model Exchange
for a model with states) and the packager.

The same runtime and spec give FMI 2.0 FMUs and FMI 3.0 FMUs (``build_fmu(spec, out_dir,
fmi_version=3)``: array variables, a structural parameter ``n``, directional and adjoint
derivatives, no event mode, early return, intermediate update or clocks; see
:mod:`fmu_src.fmi3`).  FMI 2.0 stays the default.

Public API: :class:`~fmu_src.spec.ModelSpec` and :class:`~fmu_src.spec.Variable` (the contract a
model fills in), :func:`~fmu_src.package.build_fmu` (spec → ``.fmu``) and
:func:`~fmu_src.closed_loop.closed_loop_spec` (a plant's and a controller's specs → the spec of
their sampled closed loop as one FMU).  They are imported on first use, so that
``import cosim.commands.build`` (``arnn-cosim --help``) does not import CasADi.
"""

from __future__ import annotations

import importlib

__all__ = ["ModelSpec", "Variable", "build_fmu", "closed_loop_spec"]

_HOME = {"ModelSpec": "fmu_src.spec", "Variable": "fmu_src.spec", "build_fmu": "fmu_src.package",
         "closed_loop_spec": "fmu_src.closed_loop"}


def __getattr__(name: str):
    if name in _HOME:
        return getattr(importlib.import_module(_HOME[name]), name)
    raise AttributeError(f"module 'fmu_src' has no attribute {name!r}")
