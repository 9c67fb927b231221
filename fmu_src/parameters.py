"""The one parameter-definition type of the project: plant data and controller gains alike.

A :class:`ParameterDef` declares a parameter once: its base name, whether it is one value or a
vector over the joints (or the RBF nodes), its unit, description, accepted range (checked by
:class:`fmu_src.ranges.Range`) and FMU variability.  The plant's parameter kinds
(:data:`plant.arm.PARAMETER_KINDS`, values from the arm's data) and the controllers' tables
(:mod:`controller.parameters`, defaults from the paper) are tuples of it, and both turn into
the FMU variables of :class:`fmu_src.spec.Variable`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from fmu_src.ranges import Choice, Range

#: Sizes a parameter can have: one value per joint, per RBF node, or one value.
SIZES = ("joint", "node", "scalar")


def _no_default(n: int, m: int) -> tuple[float, ...]:
    raise ValueError("this parameter has no default: its values come from the model's data")


@dataclass(frozen=True)
class ParameterDef:
    """One parameter (a scalar, or a vector over joints or RBF nodes).

    Parameters
    ----------
    name
        Base name, for example ``"L1"`` or ``"m"``; FMU names are ``L1[1]..L1[n]``.
    size
        ``"joint"`` (``n`` values), ``"node"`` (``m`` values) or ``"scalar"``.
    default
        Callable ``(n, m) -> tuple`` giving the default values (a parameter whose values come
        from data, as the plant's, has none).
    unit
        SI unit of each value.
    description
        What the parameter does and where its default comes from.
    lower, lower_strict
        Accepted range ``value >= lower`` (``> lower`` when strict); ``None``
        means any finite value.
    upper
        Inclusive upper bound (``None``: none).
    variability
        ``"fixed"`` (set before the simulation starts) or ``"tunable"`` (a master may change it
        during a run).
    type
        ``"Real"`` (default) or ``"Boolean"`` (an on/off switch: the values 0 and 1 here, an FMI
        Boolean in the FMUs, ``false``/``true`` in the parameter vocabulary).
    """

    name: str
    size: str
    default: Callable[[int, int], tuple[float, ...]] = _no_default
    unit: str = ""
    description: str = ""
    lower: float | None = None
    lower_strict: bool = False
    upper: float | None = None
    variability: str = "fixed"
    type: str = "Real"

    def __post_init__(self) -> None:
        if self.size not in SIZES:
            raise ValueError(f"parameter {self.name!r}: size must be one of {SIZES}, not {self.size!r}")
        if self.variability not in ("fixed", "tunable"):
            raise ValueError(f"parameter {self.name!r}: variability must be 'fixed' or 'tunable'")
        if self.type not in ("Real", "Boolean"):
            raise ValueError(f"parameter {self.name!r}: type must be 'Real' or 'Boolean', not {self.type!r}")

    @property
    def per_joint(self) -> bool:
        """Whether there is one value per joint."""
        return self.size == "joint"

    @property
    def range(self) -> Range | Choice:
        """The accepted values: a range, or for a Boolean the choice false / true."""
        if self.type == "Boolean":
            return Choice.of_boolean()
        return Range(self.lower, self.upper, self.lower_strict)

    def length(self, n: int, m: int) -> int:
        """Number of scalar values for ``n`` joints and ``m`` RBF nodes."""
        return {"joint": n, "node": m, "scalar": 1}[self.size]

    def fmu_names(self, n: int, m: int = 1) -> list[str]:
        """Structured FMU names: ``[name]`` for a scalar, else ``name[1]..name[k]``."""
        if self.size == "scalar":
            return [self.name]
        return [f"{self.name}[{i + 1}]" for i in range(self.length(n, m))]

    def accepts(self, value: float) -> bool:
        """Whether ``value`` is finite and inside the range."""
        return self.range.accepts(value)

    def range_text(self) -> str:
        """The range in words, e.g. ``"> 0"`` or ``"in [0, 1]"``."""
        return self.range.text()
