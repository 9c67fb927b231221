"""The boundary search of a step-size study: the runs that make each group's stable set.

After the grid (:func:`cosim.studies.plan.plan_grid`), for every (loop, variation, scheme)
group at once, in rounds (:mod:`cosim.studies.stable_set` says what each sample means):

1. **dense**: the steps ``h_a r^j`` from ``h_a`` to ``h_b`` (:meth:`~cosim.studies.stable_set.StableSet.dense_range`), run
   for ``boundary_t_stop``;
2. **below**: while a group's smallest dense sample is not stable, one more spacing below it;
3. **bisection**: every transition between neighbouring samples, at its geometric midpoint, until
   each is narrower than ``rtol``.

Each round is one :meth:`~cosim.studies.runner.Executor.run` of the runs of every group, so they
run in parallel.  Which runs are made depends only on verdicts (never on timing or the number of
workers), so the search is the same whatever runs it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from cosim.studies.plan import Case, with_step
from cosim.studies.runner import Executor, Outcome
from cosim.studies.stable_set import StableSet, midpoint

# A group of a study, (loop key, variation label, scheme), and its (case, outcome) pairs.
Group = tuple[str, str, str]
Runs = list[tuple[Case, Outcome]]

#: At most this many rounds of steps below the dense range, and of bisection.
MAX_ROUNDS = 60


def grid_sets(groups: Mapping[Group, Runs], density: int) -> dict[Group, StableSet]:
    """Each group's stable set from its grid runs alone."""
    sets = {}
    for g, members in groups.items():
        s = StableSet(density)
        for c, o in members:
            if o.row.ok:
                s.add(c.h, o.row.verdict, c.t_stop)
        sets[g] = s
    return sets


def search(ex: Executor, groups: Mapping[Group, Runs], sets: Mapping[Group, StableSet], rtol: float,
           t_stop: float, on_round: Callable[[], None] | None = None) -> Runs:
    """Run the dense sampling, the steps below it and the bisection (module docstring) into ``sets``;
    the boundary runs made, in the order they were made."""
    done: Runs = []
    template = {g: members[0][0] for g, members in groups.items()}

    def run(plan: Sequence[tuple[Group, float]], phase: str) -> None:
        cases = [with_step(template[g], h, t_stop, phase) for g, h in plan]
        for (g, _), c, o in zip(plan, cases, ex.run(cases)):
            if o.row.ok:
                sets[g].add(c.h, o.row.verdict, c.t_stop)
            done.append((c, o))
        if on_round is not None:
            on_round()

    ranges = {g: StableSet.dense_range(sets[g].ordered()) for g in groups}
    bottom = {g: min(sets[g].samples, default=0.0) for g in groups}
    run([(g, h) for g, r in ranges.items() if r is not None for h in sets[g].dense_steps(*r)], "dense")
    for _ in range(MAX_ROUNDS):  # below the dense range until a long run is stable (not below the grid)
        todo = []
        for g, r in ranges.items():
            lowest = _lowest_long(sets[g], t_stop) if r is not None else None
            if lowest is not None and not lowest.stable and sets[g].below(lowest.h) >= bottom[g] * (1 - 1e-9):
                todo.append((g, sets[g].below(lowest.h)))
        if not todo:
            break
        run(todo, "dense")
    for _ in range(MAX_ROUNDS):
        todo = [(g, midpoint(pair)) for g in groups if ranges[g] is not None for pair in sets[g].transitions(rtol)]
        if not todo:
            break
        run(todo, "bisection")
    return done


def _lowest_long(s: StableSet, t_stop: float):
    """The smallest sample that ran for the boundary search's ``t_stop``."""
    long = [x for x in s.ordered() if x.t_stop >= t_stop * (1 - 1e-9)]
    return long[0] if long else None
