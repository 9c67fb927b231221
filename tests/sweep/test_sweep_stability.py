"""The stable set (cosim.studies.stable_set) and the search that fills it (cosim.studies.search), on
verdict functions whose stable set is known: bands, islands, a limit the grid misses."""

from __future__ import annotations

import math

import pytest

from cosim.experiments.closed_loop import ClosedLoop
from cosim.studies.plan import NOMINAL, Case, SweepError
from cosim.studies.row import StudyRow
from cosim.studies.runner import Outcome
from cosim.studies.search import grid_sets, search
from cosim.studies.stable_set import Sample, StableSet, midpoint

LOOP = ClosedLoop("fake", "fake", "PDController")
GRID = [4e-3 * 2.0**-k for k in range(8)]  # 4 ms .. 31 us
T_GRID, T_LONG = 2.0, 10.0


class FakeExecutor:
    """Runs a case by asking ``verdict(h, t_stop)``; counts the runs."""

    def __init__(self, verdict):
        self.verdict, self.runs = verdict, []

    def run(self, cases):
        out = []
        for c in cases:
            self.runs.append((c.h, c.phase))
            row = StudyRow(key=f"{c.h!r}", loop=c.loop.key, label="", controller="", variation="", scheme=c.scheme,
                           h=c.h, t_stop=c.t_stop, phase=c.phase, n_steps=round(c.t_stop / c.h))
            row.verdict = self.verdict(c.h, c.t_stop)
            out.append(Outcome(row))
        return out


def study(verdict, rtol=0.01, density=8):
    ex = FakeExecutor(verdict)
    cases = [Case(LOOP, NOMINAL, "gauss-seidel", h, T_GRID) for h in GRID]
    groups = {cases[0].group: list(zip(cases, ex.run(cases)))}
    sets = grid_sets(groups, density)
    search(ex, groups, sets, rtol, T_LONG)
    return sets[cases[0].group], ex


def test_a_monotone_limit_is_bracketed_to_rtol_and_is_the_guaranteed_limit():
    h_star = 9.3e-4
    s, ex = study(lambda h, t: "stable" if h < h_star else "diverged")
    lo, hi = s.guaranteed()
    assert lo < h_star <= hi and hi / lo - 1 <= 0.01
    assert [(iv.lo, iv.below, iv.above) for iv in s.intervals()] == [(min(GRID), None, hi)]
    assert all(ph in ("grid", "dense", "bisection") for _, ph in ex.runs)


def test_the_unstable_band_and_the_island_above_it_are_both_found_and_no_limit_is_reported_above_the_band():
    """Stable below 5 ms and between 5.6 and 5.9 ms (the servo design's shape); the grid's 4 ms and
    8 ms steps say stable and unstable, nothing of the band."""
    def verdict(h, t):
        return "stable" if h < 5.0e-3 or 5.6e-3 < h < 5.9e-3 else "diverged"

    s, _ = study(verdict)
    (a, b) = s.intervals()
    assert a.hi < 5.0e-3 <= a.above and a.above / a.hi - 1 <= 0.01
    assert b.below <= 5.6e-3 < b.lo and b.hi < 5.9e-3 <= b.above
    lo, hi = s.guaranteed()
    assert (lo, hi) == (a.hi, a.above)  # the guaranteed limit stops at the band
    assert s.unstable_above()["diverged"][0] == a.above


def test_a_long_run_that_fails_where_the_short_grid_run_did_not_moves_the_limit_down():
    """Stable at 2 s up to 2 ms, at 10 s only below 0.7 ms: the samples continue below the dense range."""
    def verdict(h, t):
        return "stable" if h < (2.1e-3 if t < 5 else 7e-4) else "excessive-torque"

    s, ex = study(verdict)
    lo, hi = s.guaranteed()
    assert lo < 7e-4 <= hi and hi / lo - 1 <= 0.01
    assert min(h for h, ph in ex.runs if ph == "dense") < 7e-4


def test_no_stable_grid_step_means_nothing_to_refine():
    s, ex = study(lambda h, t: "diverged")
    assert s.guaranteed() is None and s.intervals() == [] and {ph for _, ph in ex.runs} == {"grid"}
    assert s.guaranteed_text().startswith("< ")


def test_bisection_rounds_from_one_spacing():
    """A transition inside one 9 % spacing needs ceil(log2(log(r) / log(1 + rtol))) rounds."""
    s = StableSet(8)
    h_star = 1.234e-3
    s.add(1e-3, "stable", 10.0)
    s.add(1e-3 * s.ratio ** 3, "diverged", 10.0)
    s.add(1e-3 * s.ratio ** 2, "stable", 10.0)
    rounds = 0
    while s.transitions(1e-3):
        for pair in s.transitions(1e-3):
            h = midpoint(pair)
            s.add(h, "stable" if h < h_star else "diverged", 10.0)
        rounds += 1
    lo, hi = s.guaranteed()
    assert lo < h_star <= hi and hi / lo - 1 <= 1e-3
    assert rounds == math.ceil(math.log2(math.log(s.ratio) / math.log(1.001)))


def test_dense_range_and_steps():
    pts = [Sample(h, v, 2.0) for h, v in [(1e-3, "stable"), (2e-3, "stable"), (4e-3, "diverged"), (8e-3, "stable"),
                                          (1.6e-2, "diverged")]]
    assert StableSet.dense_range(pts) == (2e-3, 1.6e-2)  # up to where every grid step above is unstable
    assert StableSet.dense_range(pts[:2]) == (2e-3, 4e-3)  # the top stable: one octave past it
    assert StableSet.dense_range([Sample(1e-3, "diverged", 2.0)]) is None
    s = StableSet(4)
    steps = s.dense_steps(1e-3, 2e-3)
    assert steps == pytest.approx([1e-3 * 2 ** (j / 4) for j in range(4)] + [2e-3])
    s.add(1e-3, "stable", 10.0)
    assert s.dense_steps(1e-3, 2e-3)[0] == pytest.approx(1e-3 * 2 ** 0.25)


def test_a_longer_run_replaces_a_shorter_ones_verdict_and_not_the_other_way():
    s = StableSet()
    s.add(1e-3, "stable", 2.0)
    s.add(1e-3, "excessive-torque", 10.0)
    s.add(1e-3, "stable", 2.0)
    assert s.samples[1e-3].verdict == "excessive-torque"


def test_bad_density_is_refused():
    with pytest.raises(SweepError, match="density must be a whole number"):
        StableSet(0)
