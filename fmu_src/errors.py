"""Errors of the FMU packager."""


class SpecError(ValueError):
    """A :class:`~fmu_src.spec.ModelSpec` is inconsistent; the message names the part to fix."""


class BuildError(RuntimeError):
    """Generating, compiling or zipping an FMU failed; the message carries the compiler's output."""


class Win64Unavailable(UserWarning):
    """The mingw-w64 cross compiler is not installed: FMUs are built for linux64 only."""
