"""The error of a step-size study set up wrongly: :class:`~cosim.studies.errors.SweepError`."""

from __future__ import annotations

from cosim.errors import CosimError


class SweepError(CosimError, ValueError):
    """A step-size study is set up wrongly (empty grid, unknown controller, bad tolerance, ...)."""
