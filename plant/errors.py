"""Errors of the plant package.

Every error a user can cause by giving the plant bad data is one of these,
raised before any CasADi call, with a message that names the parameter, the
value given and the accepted range, so no traceback from inside CasADi ever
reaches the user.
"""


class PlantError(ValueError):
    """Base class of the plant package's errors."""


class ParameterError(PlantError):
    """A parameter value is outside its accepted range (the message names both)."""


class ConfigurationError(PlantError):
    """An unknown configuration name, or data of the wrong shape (for example n < 1)."""


class ModelicaError(PlantError):
    """The Modelica source could not be written or read back with pymoca."""
