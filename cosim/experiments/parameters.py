"""A user's parameter values applied to the scenario runs, each checked before any run starts.

An assignment (:mod:`cosim.master.assignments`) targets an instance of every run (``plant``,
``controller``) or the controller of the runs that use one model (``arnn``, ``pd``, ... from
:mod:`cosim.registry`).  ``controller.name`` applies to every run whose controller has that
parameter; the runs whose controller lacks it are reported, never silently skipped, and a name that
none of the selected controllers has is an error with the closest known names.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping, Sequence

from cosim import registry
from cosim.errors import ParameterError, ScenarioError
from cosim.master.assignments import Assignment, Catalogue

#: Targets that mean an instance of every run.
INSTANCES = ("plant", "controller")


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


def resolve(
    assignments: Sequence[Assignment],
    runs: Sequence,
    catalogue: Callable[[str], Catalogue],
) -> tuple[dict[str, dict[str, dict[str, float]]], list[str]]:
    """The parameter values of each run, and notes on assignments some runs do not take.

    Parameters
    ----------
    assignments
        Parsed assignments.
    runs
        :class:`~cosim.experiments.scenarios.Run` objects (``key``, ``label``, ``controller``).
    catalogue
        Model identifier -> its :class:`~cosim.master.assignments.Catalogue`.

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
