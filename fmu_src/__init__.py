"""fmu_src: the generic FMI 2.0 Co-Simulation runtime (C, in ``c/``) and the packager.

Public API: :class:`~fmu_src.spec.ModelSpec` and :class:`~fmu_src.spec.Variable` (the contract a
model fills in) and :func:`build_fmu` (spec → ``.fmu``).
"""

from fmu_src.package import build_fmu
from fmu_src.spec import ModelSpec, Variable

__all__ = ["ModelSpec", "Variable", "build_fmu"]
