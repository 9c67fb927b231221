"""Errors of the plant package.

Every error a user can cause by giving the plant bad data is one of these, or the project's one
:class:`~fmu_src.errors.ParameterError` for a value out of its range, raised before any CasADi call, with a
message that names the parameter, the value given and the accepted range, so no traceback from
inside CasADi ever reaches the user.  All derive from :class:`fmu_src.errors.ArnnCosimError`.
"""

from fmu_src.errors import ArnnCosimError, ParameterError

__all__ = ["ConfigurationError", "ModelicaError", "ParameterError", "PlantError", "UrdfError"]


class PlantError(ArnnCosimError, ValueError):
    """Base class of the plant package's own errors."""


class ConfigurationError(PlantError):
    """An unknown configuration name, or data of the wrong shape (for example n < 1)."""


class ModelicaError(PlantError):
    """The Modelica source could not be written or read back with pymoca."""


class UrdfError(ConfigurationError):
    """A URDF file the plant cannot take as it is: the message names the joint or link and what to do."""
