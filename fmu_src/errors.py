"""The project's error hierarchy: its root, and the errors of the FMU packager.

Every error the project raises derives from :class:`ArnnCosimError`, so a caller can catch them
all with one clause; every package has its own branch under it (``plant.PlantError``,
``controller.errors.ControllerError``, ``cosim.errors.CosimError`` and the packager's errors here).
The root lives in this package because it is the bottom layer: ``fmu_src`` imports none of the
others, and each of them may import it.

A bad parameter value is the same :class:`ParameterError` wherever it is found (a plant link, a
controller gain, a value set on an FMU), raised by the one range check of :mod:`fmu_src.ranges`.
"""


class ArnnCosimError(Exception):
    """Root of every error the project raises; the message says what was wrong and what to do.

    ``exit_status`` is what the command line exits with when the error ends a command: 2 for a
    usage, configuration or input error (the default), 3 for an output or environment error.
    """

    exit_status = 2


class ParameterError(ArnnCosimError, ValueError):
    """A parameter is unknown, has the wrong number of values, or a value is out of its range.

    The message names the parameter, the value given and the accepted range.
    """


class SpecError(ArnnCosimError, ValueError):
    """A :class:`~fmu_src.spec.ModelSpec` is inconsistent; the message names the part to fix."""


class BuildError(ArnnCosimError, RuntimeError):
    """Generating, compiling or zipping an FMU failed; the message carries the compiler's output."""

    exit_status = 3


class Win64Unavailable(UserWarning):
    """The mingw-w64 cross compiler is not installed: FMUs are built for linux64 only."""
