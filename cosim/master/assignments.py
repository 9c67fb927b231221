"""Parameter values as users write them: ``instance.name=value``, checked before anything runs.

One vocabulary for every command and the Python API: the FMU variable names.

``plant.m[3]=2.0``
    One parameter of one instance, by its FMU name.
``controller.L2=40``
    The short form for a vector parameter: the base name sets *every* entry ``L2[1]..L2[n]``
    (one value), or each entry in order (``controller.L2=40,60,60``: exactly ``n`` values).
``arnn.k_M=10``
    A controller by its CLI name (:mod:`cosim.registry`): only the runs with that controller.
    ``controller.`` means the controller of every run that has the parameter.
``controller.integrator=euler``, ``arnn-servo.projection=false``
    A discrete parameter by the name of its value: an Enumeration's item (``rk4``, ``euler``; its
    integer value works too), a Boolean's ``true`` or ``false`` (or 1, 0).

:func:`parse` checks the syntax (a finite number or a word for every value); :meth:`Catalogue.expand`
checks the name (an unknown or misspelt one gets the closest known names), the count, and the
range of every value with the project's one range check (:class:`fmu_src.ranges.Range`).
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from cosim.errors import ParameterError
from fmu_src.ranges import Range

_ASSIGNMENT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_-]*)\.([A-Za-z_][A-Za-z0-9_]*(?:\[[0-9]+(?:,[0-9]+)*\])?)"
                         r"\s*=\s*(.+?)\s*$")
_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[([0-9]+)\]$")
_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
EXAMPLE = "plant.m[3]=2.0, controller.L2=40 (every joint) or controller.L2=40,60,60"


@dataclass(frozen=True)
class Assignment:
    """One parsed ``target.name=value[,value...]``.

    Parameters
    ----------
    target
        ``"plant"``, ``"controller"`` or a model's CLI name or identifier (``"arnn"``).
    name
        An FMU parameter name (``"m[3]"``) or the base name of a vector parameter (``"L2"``).
    values
        The values given, in order: finite numbers, or words (the value names of a discrete
        parameter).
    text
        The assignment as written, for messages.
    """

    target: str
    name: str
    values: tuple[float | str, ...]
    text: str


def parse_number(text: str, what: str) -> float:
    """A finite float from ``text``, or a :class:`~fmu_src.errors.ParameterError` saying which value of ``what``."""
    try:
        x = float(text)
    except ValueError:
        raise ParameterError(f"{what}: {text.strip()!r} is not a number") from None
    if not math.isfinite(x):
        raise ParameterError(f"{what}: {text.strip()!r} is not a finite number")
    return x


def _is_word(text: str) -> bool:
    """A value name (``euler``, ``false``), not a number (``nan`` and ``inf`` are numbers)."""
    try:
        float(text)
    except ValueError:
        return bool(_WORD.match(text.strip()))
    return False


def parse(text: str) -> Assignment:
    """Parse ``"target.name=value[,value...]"``.

    Raises
    ------
    ParameterError
        The text is not of that form, or a value is not a finite number.
    """
    m = _ASSIGNMENT.match(text)
    if not m:
        raise ParameterError(f"parameter assignment {text!r} must read instance.name=value, for example {EXAMPLE}")
    target, name, rhs = m.groups()
    values = tuple(v.strip() if _is_word(v) else parse_number(v, f"parameter assignment {text!r}")
                   for v in rhs.split(","))
    return Assignment(target, name, values, text.strip())


def parse_all(texts: Iterable[str]) -> list[Assignment]:
    """:func:`parse` of each text; a name assigned twice is an error (which value would win?)."""
    out: list[Assignment] = []
    for t in texts:
        a = parse(t)
        for b in out:
            if (b.target, b.name) == (a.target, a.name):
                raise ParameterError(f"{a.target}.{a.name} is assigned twice ({b.text!r} and {a.text!r}); "
                                     "give it once")
        out.append(a)
    return out


@dataclass(frozen=True)
class Catalogue:
    """The parameters one FMU has, with their ranges, and its other variables' names.

    Parameters
    ----------
    owner
        The FMU's model identifier, for messages.
    parameters
        FMU parameter name -> accepted values (a :class:`fmu_src.ranges.Range`, or the
        :class:`fmu_src.ranges.Choice` of a Boolean or Enumeration), in declaration order.
    others
        Names of the FMU's other variables -> their causality (``"output"``, ``"input"``, ...),
        so that a misdirected name gets a precise message.
    """

    owner: str
    parameters: Mapping[str, Range]
    others: Mapping[str, str]

    @classmethod
    def of_spec(cls, spec) -> Catalogue:
        """From a :class:`fmu_src.spec.ModelSpec` (exact ranges, strict lower bounds included),
        plus the runtime parameter every FMU gets (``max_internal_step``)."""
        from fmu_src.variables import variable_table

        params, others = {}, {}
        for row in variable_table(spec):
            if row.causality == "parameter":
                params[row.name] = row.variable.range
            else:
                others[row.name] = row.causality
        return cls(spec.model_identifier, params, others)

    @classmethod
    def of_description(cls, md) -> Catalogue:
        """From an FMU's model description (``fmpy.read_model_description``): ``min``/``max``
        as inclusive bounds of a Real, the values of a Boolean or Enumeration."""
        from fmu_src.ranges import Choice

        params, others = {}, {}
        for v in md.modelVariables:
            if v.causality == "parameter" and v.type == "Real":
                lo = None if v.min in (None, "") else float(v.min)
                hi = None if v.max in (None, "") else float(v.max)
                params[v.name] = Range(lo, hi)
            elif v.causality == "parameter" and v.type == "Boolean":
                params[v.name] = Choice.of_boolean()
            elif v.causality == "parameter" and v.type == "Enumeration" and v.declaredType is not None:
                params[v.name] = Choice(tuple((i.name, int(i.value)) for i in v.declaredType.items))
            else:
                others[v.name] = v.causality
        return cls(md.modelName if not getattr(md, "coSimulation", None)
                   else md.coSimulation.modelIdentifier, params, others)

    def entries(self, base: str) -> list[str]:
        """``base[1]..base[k]`` of a vector parameter, in index order (empty if there is none)."""
        found = [(int(m.group(2)), n) for n in self.parameters
                 if (m := _INDEXED.match(n)) and m.group(1) == base]
        return [n for _, n in sorted(found)]

    def has(self, name: str) -> bool:
        """Whether ``name`` is a parameter or the base name of a vector parameter of this FMU."""
        return name in self.parameters or bool(self.entries(name))

    def unknown_message(self, a: Assignment) -> str:
        """Why ``a.name`` is not a parameter here, with the closest known names."""
        if a.name in self.others:
            return (f"{a.target}.{a.name}: {a.name!r} is an {self.others[a.name]} of {self.owner}, not a "
                    "parameter; only parameters can be set")
        bases = {m.group(1) for n in self.parameters if (m := _INDEXED.match(n))}
        close = difflib.get_close_matches(a.name, [*self.parameters, *sorted(bases)], n=3, cutoff=0.6)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        return f"{a.target}.{a.name}: {self.owner} has no parameter {a.name!r}{hint}"

    def expand(self, a: Assignment) -> dict[str, float]:
        """``{FMU name: value}`` of ``a`` on this FMU, every value checked against its range.

        Raises
        ------
        ParameterError
            Unknown name (with a did-you-mean), a count that is neither 1 nor the vector's
            length, or a value out of range.
        """
        if a.name in self.parameters:
            if len(a.values) != 1:
                raise ParameterError(f"{a.text}: {a.name!r} is one value, {len(a.values)} were given")
            names = [a.name]
        else:
            names = self.entries(a.name)
            if not names:
                raise ParameterError(self.unknown_message(a))
            if len(a.values) not in (1, len(names)):
                raise ParameterError(
                    f"{a.text}: {a.name!r} of {self.owner} has {len(names)} entries ({names[0]}..{names[-1]}); "
                    f"give 1 value (every entry) or {len(names)}, not {len(a.values)}")
        values = a.values * len(names) if len(a.values) == 1 else a.values
        return {n: self.parameters[n].check(n, v, owner=self.owner) for n, v in zip(names, values)}
