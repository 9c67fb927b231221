"""Errors of the co-simulation master.

Every message names the thing that is wrong (FMU instance, variable,
connection, file) and says what to do about it.
"""

from __future__ import annotations

from fmu_src.errors import ArnnCosimError, ParameterError

__all__ = ["ArnnCosimError", "ConnectionConfigError", "CosimError", "FMUCallError", "FMULoadError",
           "OutputError", "ParameterError", "ResultFileError", "ScenarioError"]


class CosimError(ArnnCosimError, RuntimeError):
    """Base class of the errors of :mod:`cosim` (a bad parameter value is the project's one
    :class:`~fmu_src.errors.ParameterError`; catch :class:`~fmu_src.errors.ArnnCosimError` for every
    error of the project)."""


class ConnectionConfigError(CosimError, ValueError):
    """The declared connections do not fit the FMUs' model descriptions.

    Raised before anything runs: an unknown instance or variable name, a
    type or causality mismatch, an input connected twice, or an input left
    unconnected.
    """


class FMULoadError(CosimError):
    """An FMU file is missing, is not a zip archive, or has an unreadable model description."""


class FMUCallError(CosimError):
    """An FMI call returned ``fmi2Error``/``fmi2Fatal`` outside the stepping loop (set-up or initialisation)."""


class ScenarioError(CosimError, ValueError):
    """A scenario or run name is unknown, or a scenario's data is inconsistent."""


class OutputError(CosimError):
    """An output cannot be written: the folder is not writable, is a file, or another invocation
    is writing into it.  Found before any work starts."""

    exit_status = 3


class ResultFileError(CosimError):
    """A saved result cannot be read back (missing or inconsistent files)."""
