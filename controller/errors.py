"""Errors of the controller package."""


class ControllerError(ValueError):
    """Base class of the controller package's errors."""


class ParameterError(ControllerError):
    """A controller parameter is unknown, has the wrong length, or is out of its range.

    The message names the parameter, the value given and the accepted range.
    """


class DimensionError(ControllerError):
    """A controller was asked for an unsupported size (number of joints or RBF nodes)."""
