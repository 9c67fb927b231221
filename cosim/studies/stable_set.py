"""The stable set of one loop over the step ``h``: dense samples, every transition bisected, intervals.

Stability need not be monotone in ``h``: the servo ARNN is bounded up to about 5 ms, not at
5.25 and 5.5 ms, and bounded again at 5.66 ms.  A study therefore does not bracket "the" limit
between two grid steps; it samples ``h`` densely over the region where the verdict changes and
reports every stable interval it found, and the one number a user can rely on:

Samples (:meth:`StableSet.dense_steps`)
    ``h_a r^j`` with ``r = 2^(1/density)`` (``density`` samples per octave, default
    :data:`DEFAULT_DENSITY` = 8, a spacing of 9 %), from ``h_a``, the largest grid step at and
    below which every grid step is stable, up to ``h_b``, the grid step above which every grid
    step is unstable (one octave past the grid's top when its top step is stable).  A band of
    the other verdict narrower than one spacing can fall between two samples: the density is the
    resolution of the stable set.  Eight per octave resolves the servo ARNN's unstable band
    (5.0-5.6 ms, 12 % wide, more than one spacing); ``--density`` sets it.  When the sample at
    ``h_a`` is not stable (a longer run than the grid's finds what the grid missed), samples
    continue below it, one spacing at a time, until one is stable.
Transitions (:meth:`StableSet.transitions`)
    Every pair of neighbouring samples with different verdicts is bisected geometrically,
    ``h = sqrt(h_1 h_2)``, until ``h_2 / h_1 - 1 <= rtol``; each bisection run is a new sample.
Intervals (:meth:`StableSet.intervals`)
    The maximal runs of stable samples, each end bracketed by its unstable neighbour (``None``:
    none was sampled beyond it).
The guaranteed limit (:meth:`StableSet.guaranteed`)
    The largest sampled ``h_g`` such that every sampled step ``h <= h_g`` is stable, with the
    first unstable sample above it: the true boundary of the verdict lies in between, and no
    step above an unstable sample is ever reported.  Below the dense range the samples are the
    grid's runs.

Each ``h`` is judged by its longest run (the boundary search's 10 s runs over the grid's 2 s
ones, :mod:`cosim.studies.sweep`).  Which runs are made depends only on verdicts, so the set is
the same whatever runs the study.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from cosim.studies.errors import SweepError

#: Default samples per octave of the dense sampling (module docstring).
DEFAULT_DENSITY = 8


@dataclass(frozen=True)
class Sample:
    """One judged step: ``h`` (s), its verdict label and how long it ran (s)."""

    h: float
    verdict: str
    t_stop: float

    @property
    def stable(self) -> bool:
        return self.verdict == "stable"


@dataclass(frozen=True)
class Interval:
    """A maximal run of stable samples ``[lo, hi]``, with the unstable samples ``below`` and
    ``above`` it (``None``: nothing sampled there)."""

    lo: float
    hi: float
    below: float | None
    above: float | None

    def text(self) -> str:
        left = f"({self.below:.4g}) " if self.below is not None else ""
        right = f" ({self.above:.4g})" if self.above is not None else " (open)"
        return f"{left}{self.lo:.4g}..{self.hi:.4g}{right}"


@dataclass
class StableSet:
    """The samples of one (loop, variation, scheme) group and what they say (module docstring)."""

    density: int = DEFAULT_DENSITY
    samples: dict[float, Sample] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.density, bool) or int(self.density) != self.density or self.density < 1:
            raise SweepError(f"density must be a whole number of samples per octave >= 1, not {self.density!r}")

    @property
    def ratio(self) -> float:
        """The dense spacing ``r = 2^(1/density)``."""
        return 2.0 ** (1.0 / self.density)

    def add(self, h: float, verdict: str, t_stop: float) -> None:
        """Record the verdict of a run at ``h``; a longer run replaces a shorter one's verdict."""
        h = float(h)
        old = self.samples.get(h)
        if old is None or t_stop >= old.t_stop:
            self.samples[h] = Sample(h, verdict, float(t_stop))

    def ordered(self) -> list[Sample]:
        return [self.samples[h] for h in sorted(self.samples)]

    # -- what to run ---------------------------------------------------------

    @staticmethod
    def dense_range(grid: Iterable[Sample]) -> tuple[float, float] | None:
        """``(h_a, h_b)`` of the dense sampling from the grid's samples (module docstring); ``None``
        when no grid step is stable (nothing to refine: the set is empty down to the grid's bottom)."""
        pts = sorted(grid, key=lambda s: s.h)
        below = 0
        while below < len(pts) and pts[below].stable:
            below += 1
        if below == 0:
            return None
        h_a = pts[below - 1].h
        last_stable = max(s.h for s in pts if s.stable)
        above = [s.h for s in pts if s.h > last_stable]
        h_b = min(above) if above else 2.0 * pts[-1].h
        return h_a, h_b

    def dense_steps(self, h_a: float, h_b: float) -> list[float]:
        """``h_a r^j`` for ``j = 0, 1, ...`` up to ``h_b`` (and ``h_b`` itself), not yet sampled."""
        out, j = [], 0
        while True:
            h = h_a * self.ratio ** j
            if h >= h_b * (1 - 1e-9):
                break
            out.append(h)
            j += 1
        out.append(h_b)
        return [h for h in out if not self._known(h)]

    def below(self, h: float) -> float:
        """The dense step one spacing below ``h``."""
        return h / self.ratio

    def transitions(self, rtol: float) -> list[tuple[float, float]]:
        """Neighbouring samples ``(h_1, h_2)`` with different verdicts and ``h_2 / h_1 - 1 > rtol``."""
        pts = self.ordered()
        return [(a.h, b.h) for a, b in zip(pts, pts[1:]) if a.stable != b.stable and b.h / a.h - 1 > rtol]

    def _known(self, h: float) -> bool:
        return any(abs(h / x - 1) < 1e-9 for x in self.samples)

    # -- what it says ----------------------------------------------------------

    def intervals(self) -> list[Interval]:
        """The maximal runs of stable samples, in increasing ``h``."""
        pts = self.ordered()
        out, k = [], 0
        while k < len(pts):
            if not pts[k].stable:
                k += 1
                continue
            j = k
            while j + 1 < len(pts) and pts[j + 1].stable:
                j += 1
            out.append(Interval(pts[k].h, pts[j].h, pts[k - 1].h if k > 0 else None,
                                pts[j + 1].h if j + 1 < len(pts) else None))
            k = j + 1
        return out

    def guaranteed(self) -> tuple[float, float | None] | None:
        """``(h_g, h_next)``: the largest sample with every sample at and below it stable, and the
        first (unstable) sample above it (``None``: every sample stable); ``None`` when the smallest
        sample is not stable."""
        pts = self.ordered()
        if not pts or not pts[0].stable:
            return None
        k = 0
        while k + 1 < len(pts) and pts[k + 1].stable:
            k += 1
        return pts[k].h, (pts[k + 1].h if k + 1 < len(pts) else None)

    def unstable_above(self) -> dict[str, tuple[float, float]]:
        """Above the guaranteed limit: each verdict label found, with the range of ``h`` it covers."""
        g = self.guaranteed()
        h_g = g[0] if g is not None else 0.0
        out: dict[str, tuple[float, float]] = {}
        for s in self.ordered():
            if s.h > h_g and not s.stable:
                lo, hi = out.get(s.verdict, (s.h, s.h))
                out[s.verdict] = (min(lo, s.h), max(hi, s.h))
        return out

    def guaranteed_text(self) -> str:
        g = self.guaranteed()
        if g is None:
            pts = self.ordered()
            return f"< {pts[0].h:.4g} (no sampled step stable)" if pts else "-"
        if g[1] is None:
            return f">= {g[0]:.4g} (every sampled step stable)"
        return f"{g[0]:.4g} .. {g[1]:.4g}"

    def intervals_text(self) -> str:
        ivs = self.intervals()
        return " U ".join(iv.text() for iv in ivs) if ivs else "empty"

    def above_text(self) -> str:
        above = self.unstable_above()
        if not above:
            return "-"
        return ", ".join(f"{label} {lo:.3g}" + (f"-{hi:.3g}" if hi > lo else "")
                         for label, (lo, hi) in sorted(above.items(), key=lambda kv: kv[1][0]))

    def to_json(self) -> dict:
        g = self.guaranteed()
        return {"density": self.density,
                "guaranteed": None if g is None else {"h_stable": g[0], "h_unstable": g[1]},
                "intervals": [{"lo": iv.lo, "hi": iv.hi, "unstable_below": iv.below, "unstable_above": iv.above}
                              for iv in self.intervals()],
                "unstable_above": {k: list(v) for k, v in self.unstable_above().items()},
                "samples": [{"h": s.h, "verdict": s.verdict, "t_stop": s.t_stop} for s in self.ordered()]}


def midpoint(pair: Sequence[float]) -> float:
    """The geometric midpoint ``sqrt(h_1 h_2)`` of a transition."""
    return math.sqrt(pair[0] * pair[1])
