"""The parameter vocabulary: ``instance.name=value`` as users write it, checked and applied to runs.

One vocabulary for every command, experiment file and the Python API: the FMU variable names.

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

:func:`parse` checks the syntax, every value that is not a word with the one number parser
:func:`~cosim.experiments.number_syntax.parse_number` (the number syntax experiment files share;
decimal, finite, at most :data:`~cosim.experiments.number_syntax.MAX_DIGITS` significant digits: ``1_5``, ``0x10`` or a
400-digit integer are refused, not read as 15, 16 or infinity); :meth:`Catalogue.expand` checks
the name (an unknown or misspelt one gets the closest known names), the count, and the range of
every value with the project's one range check (:class:`fmu_src.ranges.Range`).  :func:`resolve`
applies assignments to the closed loops of a campaign: ``controller.name`` applies to every loop
whose controller has that parameter; the loops whose controller lacks it are reported, never
silently skipped, and a name that none of the selected controllers has is an error with the
closest known names.
"""

from __future__ import annotations

import difflib
import functools
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

from cosim import registry
from cosim.errors import ParameterError, ScenarioError
from cosim.experiments.number_syntax import parse_number
from fmu_src.ranges import Range
from fmu_src.variables import variable_table

_ASSIGNMENT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_-]*)\.([A-Za-z_][A-Za-z0-9_]*(?:\[[0-9]+(?:,[0-9]+)*\])?)"
                         r"\s*=\s*(.+?)\s*$")
_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[([0-9]+)\]$")
#: The value name of a discrete parameter (``euler``, ``false``).
_WORD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
EXAMPLE = "plant.m[3]=2.0, controller.L2=40 (every joint) or controller.L2=40,60,60"

#: Targets that mean an instance of every run.
INSTANCES = ("plant", "controller")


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
        parameter, checked by its :class:`fmu_src.ranges.Choice`).
    text
        The assignment as written, for messages.
    """

    target: str
    name: str
    values: tuple[float | str, ...]
    text: str


def _is_word(text: str) -> bool:
    """A value name (``euler``, ``false``), not a number; ``nan`` and ``inf`` are neither: they
    go to :func:`~cosim.experiments.number_syntax.parse_number`, which refuses them with its reason."""
    t = text.strip()
    return bool(_WORD.match(t)) and t.lower().lstrip("+-") not in ("inf", "infinity", "nan")


def parse(text: str) -> Assignment:
    """Parse ``"target.name=value[,value...]"``.

    Raises
    ------
    ParameterError
        The text is not of that form, or a value is neither a finite number nor a word.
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
        params, others = {}, {}
        for row in variable_table(spec):
            if row.causality == "parameter":
                params[row.name] = row.variable.range
            else:
                others[row.name] = row.causality
        return cls(spec.model_identifier, params, others)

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


def _target_model(a: Assignment) -> str | None:
    """The controller identifier an assignment is restricted to (``None``: an instance of every run)."""
    if a.target in INSTANCES:
        return None
    try:
        return registry.controller(a.target).identifier
    except ScenarioError:
        known = [*INSTANCES, *(m.cli_name for m in registry.CONTROLLERS.values())]
        close = difflib.get_close_matches(a.target, known, n=2)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ParameterError(f"{a.text}: unknown instance {a.target!r}{hint} (instances: "
                             f"{', '.join(known)})") from None


@functools.lru_cache(maxsize=None)
def catalogue(identifier: str) -> Catalogue:
    """The :class:`Catalogue` of the model ``identifier`` of :mod:`cosim.registry` (its spec built once)."""
    return Catalogue.of_spec(registry.spec(identifier))


def resolve(
    assignments: Sequence[Assignment],
    runs: Sequence,
    catalogue: Callable[[str], Catalogue] = catalogue,
) -> tuple[dict[str, dict[str, dict[str, float]]], list[str]]:
    """The parameter values of each run, and notes on assignments some runs do not take.

    Parameters
    ----------
    assignments
        Parsed assignments.
    runs
        The closed loops (:class:`~cosim.experiments.closed_loop.ClosedLoop`: ``key``,
        ``controller``).
    catalogue
        Model identifier -> its :class:`Catalogue` (default: from the registry's specs).

    Returns
    -------
    values, notes
        ``{run key: {"plant": {...}, "controller": {...}}}`` (only what the assignments set) and
        one line per (assignment, runs that do not take it).

    Raises
    ------
    ParameterError
        An unknown instance or name, a wrong count, a value out of range, or an assignment that
        no selected run takes.
    """
    plant_cat = catalogue(registry.PLANT.identifier)
    values: dict[str, dict[str, dict[str, float]]] = {r.key: {"plant": {}, "controller": {}} for r in runs}
    notes: list[str] = []
    for a in assignments:
        only = _target_model(a)
        if a.target == "plant":
            expanded = plant_cat.expand(a)
            for r in runs:
                values[r.key]["plant"].update(expanded)
            continue
        chosen = [r for r in runs if only is None or r.controller == only]
        if not chosen:
            raise ParameterError(f"{a.text}: no selected run uses {a.target!r}; its runs are in other scenarios")
        taking = [r for r in chosen if catalogue(r.controller).has(a.name)]
        if not taking:
            raise ParameterError(catalogue(chosen[0].controller).unknown_message(a))
        for r in taking:
            values[r.key]["controller"].update(catalogue(r.controller).expand(a))
        skipped = [r for r in chosen if r not in taking]
        if skipped:
            notes.append(f"note: {a.text} is not a parameter of "
                         f"{', '.join(sorted({r.controller for r in skipped}))}; runs "
                         f"{', '.join(r.key for r in skipped)} keep their value")
    return values, notes


def merged(base: Mapping[str, Mapping[str, float]], extra: Mapping[str, Mapping[str, float]]
           ) -> dict[str, dict[str, float]]:
    """``base`` with ``extra`` on top, per instance (neither is changed)."""
    out = {inst: dict(v) for inst, v in base.items()}
    for inst, v in extra.items():
        out.setdefault(inst, {}).update(v)
    return out
