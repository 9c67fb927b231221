"""The one range check of every parameter value: plant data, controller gains, FMU variables.

A range is ``lower <= value <= upper`` (``lower < value`` when ``lower_strict``), either bound
optional, and the value always finite.  The C runtime enforces the same ranges, declared in each
FMU's variable table, when a value is set on an FMU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmu_src.errors import ParameterError


@dataclass(frozen=True)
class Range:
    """An accepted range of a real parameter.

    Parameters
    ----------
    lower, upper
        Bounds; ``None`` means unbounded on that side.
    lower_strict
        Make ``lower`` exclusive (for example a width that must be > 0).
    """

    lower: float | None = None
    upper: float | None = None
    lower_strict: bool = False

    def accepts(self, value: float) -> bool:
        """Whether ``value`` is finite and inside the range."""
        if not math.isfinite(value):
            return False
        if self.lower is not None and (value < self.lower or (self.lower_strict and value == self.lower)):
            return False
        return self.upper is None or value <= self.upper

    def text(self) -> str:
        """The range in words for messages: ``"> 0"``, ``">= 0"``, ``"<= 1"``, ``"in (0, 1]"``, ``"finite"``."""
        lo, hi = self.lower, self.upper
        if lo is None and hi is None:
            return "finite"
        if hi is None:
            return f"{'>' if self.lower_strict else '>='} {lo:g}"
        if lo is None:
            return f"<= {hi:g}"
        return f"in {'(' if self.lower_strict else '['}{lo:g}, {hi:g}]"

    def check(self, name: str, value: object, owner: str = "") -> float:
        """``value`` as a float, or a :class:`~fmu_src.errors.ParameterError` naming ``name``, the value and the range.

        Parameters
        ----------
        name
            The parameter's name as the user writes it (``"m[1]"``, ``"L2[3]"``).
        value
            A real number (a bool, a string or anything not convertible is refused).
        owner
            What the parameter belongs to, put before it in the message (``"ARNNController"``).
        """
        what = f"{owner + ' ' if owner else ''}parameter {name!r}"
        if isinstance(value, bool):
            raise ParameterError(f"{what} = {value!r} is a bool, not a number: it must be {self.text()}")
        try:
            x = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise ParameterError(f"{what} = {value!r} is not a number: it must be {self.text()}") from None
        if not self.accepts(x):
            raise ParameterError(f"{what} = {x!r} is out of range: it must be {self.text()}")
        return x


@dataclass(frozen=True)
class Choice:
    """The accepted values of a discrete parameter: a Boolean (``false``, ``true``) or an
    Enumeration (its items ``(name, value)``, values consecutive integers).

    Parameters
    ----------
    items
        ``(name, value)`` pairs, for example ``(("rk4", 0), ("euler", 1))``; a Boolean has
        ``(("false", 0), ("true", 1))``.
    boolean
        Whether it is a Boolean (then Python ``True``/``False`` are its values too).
    """

    items: tuple[tuple[str, int], ...]
    boolean: bool = False

    @classmethod
    def of_boolean(cls) -> Choice:
        return cls((("false", 0), ("true", 1)), boolean=True)

    @property
    def lower(self) -> int:
        return min(v for _, v in self.items)

    @property
    def upper(self) -> int:
        return max(v for _, v in self.items)

    def accepts(self, value: float) -> bool:
        """Whether ``value`` is one of the item values."""
        return isinstance(value, (int, float)) and math.isfinite(value) and any(value == v for _, v in self.items)

    def text(self) -> str:
        """The accepted values in words: ``"false or true"``, ``"rk4 (0) or euler (1)"``."""
        if self.boolean:
            return "false or true"
        return " or ".join(f"{name} ({value})" for name, value in self.items)

    def check(self, name: str, value: object, owner: str = "") -> bool | int:
        """The value of ``value`` (an item name, its integer value, or for a Boolean a bool or
        0/1), or a :class:`~fmu_src.errors.ParameterError` naming ``name``, the value and the
        accepted values.  A Boolean gives a bool, an Enumeration its item's integer value."""
        what = f"{owner + ' ' if owner else ''}parameter {name!r}"
        by_name = {n.lower(): v for n, v in self.items}
        found = None
        if isinstance(value, str):
            found = by_name.get(value.strip().lower())
        elif isinstance(value, bool):
            found = int(value) if self.boolean else None
        elif isinstance(value, (int, float)) and self.accepts(value):
            found = int(value)
        if found is None:
            raise ParameterError(f"{what} = {value!r} is refused: it must be {self.text()}")
        return bool(found) if self.boolean else found
