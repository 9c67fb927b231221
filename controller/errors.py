"""Errors of the controller package; all derive from :class:`fmu_src.errors.ArnnCosimError`.

A value out of its range is the project's one :class:`fmu_src.errors.ParameterError` (re-exported here).
"""

from fmu_src.errors import ArnnCosimError, ParameterError

__all__ = ["ControllerError", "DimensionError", "ParameterError"]


class ControllerError(ArnnCosimError, ValueError):
    """Base class of the controller package's own errors."""


class DimensionError(ControllerError):
    """A controller was asked for an unsupported size (number of joints or RBF nodes)."""
