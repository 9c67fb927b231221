"""The paper's claims under every defensible reading: the sensitivity study behind ``arnn-cosim claims``.

A *selection* (:class:`cosim.experiments.readings.Selection`) is one choice for each reading the
paper leaves open; under each, the claims of :mod:`cosim.experiments.claims` are tested on their
seven runs (``arnn_dist``, ``rbfnn_dist``, ``arnn_nodist``, ``arnn_payload``, ``rbfnn_payload``,
``arnn_mismatch``, ``rbfnn_mismatch``).  A run depends only on the readings that touch its
controller and the plant (the RBF width changes the ARNN's runs, the baseline's settings the
RBFNN's), so the study plans each distinct run once (:func:`plan`) and every selection reads the
runs it needs.

The full grid (every reading, :func:`cosim.experiments.readings.grid`) is 2 x 3 x 4 x 2 x 2 x 2 x 2
= 384 selections.  An ARNN run depends on the width, xi, the ARNN's L2 (60 or 40), the rates, the
rows and the plant (2 x 3 x 2 x 2 x 2 x 2 = 96 combinations, four runs each), an RBFNN run on xi,
its L2, the plant and its settings (3 x 2 x 2 x 2 = 24, three runs each): 456 runs of 10 s at
h = 1e-5 s, 1 to 3 s each (about 12 minutes on two cores).  A run is a pure function of its
inputs (:meth:`StudyRun.key`: the sha256 of the loop, its parameters, the step, the stop time and
both FMU files); :mod:`cosim.studies.claims` runs the plan on local worker processes or a Dask
cluster, with a cache that a restart reads back, and returns a :class:`SensitivityStudy`.

Each verdict, per selection, then gives per claim (:class:`SensitivityStudy`):

* the count of selections under which it is reproduced, partly, not reproduced;
* what it *depends on*: a reading on which the verdict depends is one for which some two
  selections that differ in that reading alone get different verdicts; the count of such groups
  out of all groups is given (``depends on baseline (96 of 96)``: the baseline's settings decide
  the verdict under every combination of the other readings);
* per choice of each reading, how many of the selections with that choice reproduce it.

What the docs and the main job read of the study's record is :mod:`cosim.experiments.sensitivity_record`.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from cosim.errors import CosimError
from cosim.experiments import readings as rd
from cosim.experiments.claims import (
    CLAIM_KEYS, CLAIM_RUNS, RUN_SCENARIO, Claim, RunSummary, evaluate_summaries,
)
from cosim.experiments.closed_loop import ClosedLoop
from cosim.experiments.scenarios import DEFAULT_H, MISMATCH, SCENARIOS, T_STOP, Scenario, mismatch_parameters
from cosim.experiments.text import wrap
from cosim.results import strict_json
from cosim.results.atomic import atomic_write_text

#: Bump when the meaning of a cached outcome changes.
SCHEMA = 1
#: The loops of the claims' runs, by key.
CLAIM_LOOPS: Mapping[str, ClosedLoop] = {r.key: r for name in ("fig4", "fig5", "payload", "mismatch")
                                         for r in SCENARIOS[name].runs if r.key in CLAIM_RUNS}
#: Where ``arnn-cosim claims`` writes by default, and the record's name in it.
DEFAULT_OUT = Path("results") / "claims"
RECORD_NAME = "sensitivity.json"
#: The record without the metric values of every reading
#: (:func:`cosim.experiments.sensitivity_record.summary_record`): what the docs keep.
SUMMARY_NAME = "sensitivity-summary.json"
#: Verdict codes of the compact table.
CODES = {"reproduced": "R", "partly": "P", "not reproduced": "N", "not evaluated": "-"}


class SensitivityError(CosimError, ValueError):
    """The sensitivity study is set up wrongly (an unknown reading, a bad stop time, ...)."""


# --- what to run ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class StudyRun:
    """One run of the study: a claim loop with a selection's parameters folded in.

    ``learned``: record the ARNN's weights and compare its model with the plant's
    (:mod:`cosim.experiments.leakage`).
    """

    loop: ClosedLoop
    scenario: str
    h: float
    t_stop: float
    scheme: str = "gauss-seidel"
    learned: bool = False

    def settings(self) -> Scenario:
        """The scenario's settings, its metric window kept inside a shortened run."""
        sc = SCENARIOS[self.scenario]
        return replace(sc, transient=min(sc.transient, self.t_stop / 2), t_stop=self.t_stop, h=self.h)

    def inputs(self, sha: Mapping[str, str]) -> dict:
        """Everything that determines the outcome, as JSON-ready data."""
        p = self.loop.parameters()
        return {"schema": SCHEMA, "loop": self.loop.key,
                "plant": [self.loop.plant, sha[self.loop.plant]],
                "controller": [self.loop.controller, sha[self.loop.controller]],
                "parameters": {k: sorted((n, repr(float(v))) for n, v in p[k].items()) for k in p},
                "events": [[repr(e.time), e.instance, e.name, repr(float(e.value))]
                           for e in self.loop.events_until(self.t_stop)],
                "h": repr(float(self.h)), "t_stop": repr(float(self.t_stop)), "scheme": self.scheme,
                "learned": self.learned}

    def key(self, sha: Mapping[str, str]) -> str:
        """sha256 (first 20 hex digits) of :meth:`inputs`: the run's cache entry."""
        text = json.dumps(self.inputs(sha), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    def identity(self) -> str:
        """What makes two planned runs the same run (the FMU files aside)."""
        return json.dumps(self.inputs({self.loop.plant: "", self.loop.controller: ""}), sort_keys=True)


@dataclass(frozen=True)
class Plan:
    """The distinct runs and, per selection, the index of each of its claim runs."""

    selections: tuple[rd.Selection, ...]
    runs: tuple[StudyRun, ...]
    members: tuple[Mapping[str, int], ...]
    varied: tuple[str, ...]


def _loop_for(loop: ClosedLoop, selection: rd.Selection, overrides: Mapping[str, Mapping[str, float]]) -> ClosedLoop:
    """``loop`` with the selection's parameters: its assignments, and the plant's link model."""
    link = selection.link_model
    plant = dict(loop.plant_parameters)
    if loop.key.endswith("_mismatch"):
        plant.update(mismatch_parameters(MISMATCH, link))
    elif link != "tip":
        plant.update(rd.link_model_parameters(link))
    plant.update(overrides.get("plant", {}))
    controller = {**dict(loop.controller_parameters), **overrides.get("controller", {})}
    return replace(loop, plant_parameters=plant, controller_parameters=controller)


def claim_loops(arnn_model: str = "arnn") -> list[ClosedLoop]:
    """The claim loops, the ARNN's on the FMU ``arnn_model`` (a CLI name of :mod:`cosim.registry`)."""
    from cosim import registry

    ident = registry.controller(arnn_model).identifier
    return [replace(lp, controller=ident) if lp.controller == registry.ARNN.identifier else lp
            for lp in CLAIM_LOOPS.values()]


def plan(selections: Sequence[rd.Selection], t_stop: float = T_STOP, h: float = DEFAULT_H,
         scheme: str = "gauss-seidel", varied: Sequence[str] = ()) -> Plan:
    """The runs of ``selections``, each distinct run once.

    Every selection's assignments are checked (names, counts, ranges) against the FMUs' parameter
    tables before anything runs (:func:`cosim.experiments.parameters.resolve`).
    """
    from cosim.experiments.parameters import parse_all, resolve

    for what, v in (("t_stop", t_stop), ("h", h)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise SensitivityError(f"{what} = {v!r} must be a finite number of seconds > 0")
    index: dict[str, int] = {}
    runs: list[StudyRun] = []
    members = []
    for sel in selections:
        loops = claim_loops(sel.arnn_model)
        overrides, _ = resolve(parse_all(sel.assignments_for_runs()), loops)
        mine = {}
        for lp in loops:
            run = StudyRun(_loop_for(lp, sel, overrides[lp.key]), RUN_SCENARIO[lp.key], float(h), float(t_stop),
                           scheme, learned=lp.key == "arnn_dist")
            ident = run.identity()
            if ident not in index:
                index[ident] = len(runs)
                runs.append(run)
            mine[lp.key] = index[ident]
        members.append(mine)
    return Plan(tuple(selections), tuple(runs), tuple(members), tuple(varied))


# --- one run, in a worker ---------------------------------------------------------------------------

@dataclass
class RunOutcome:
    """What one run returns: its claims summary, and for a ``learned`` run the networks' model."""

    key: str
    loop: str
    summary: RunSummary | None = None
    learned: dict | None = None
    series: dict | None = None
    wall_s: float = 0.0
    divergence: str = ""
    error: str = ""

    def to_json(self) -> dict:
        return {"key": self.key, "loop": self.loop, "summary": None if self.summary is None else self.summary.to_json(),
                "learned": self.learned, "series": self.series, "wall_s": self.wall_s,
                "divergence": self.divergence, "error": self.error}

    @classmethod
    def from_json(cls, d: Mapping) -> RunOutcome:
        return cls(d["key"], d["loop"], None if d["summary"] is None else RunSummary.from_json(d["summary"]),
                   d["learned"], d["series"], float(d["wall_s"]), d["divergence"], d["error"])


# --- the verdicts, and what they depend on ---------------------------------------------------------

@dataclass
class SensitivityStudy:
    """The claims under every selection of a study, and their analysis (module docstring)."""

    plan: Plan
    outcomes: list[RunOutcome]
    timing: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.claims: list[list[Claim]] = [self._claims(i) for i in range(len(self.plan.selections))]

    def _claims(self, i: int) -> list[Claim]:
        summaries = {k: self.outcomes[j].summary for k, j in self.plan.members[i].items()
                     if self.outcomes[j].summary is not None}
        transient = self.plan.runs[self.plan.members[i]["arnn_dist"]].settings().transient
        return evaluate_summaries(summaries, transient)

    @property
    def t_stop(self) -> float:
        return self.plan.runs[0].t_stop

    @property
    def h(self) -> float:
        return self.plan.runs[0].h

    def verdicts(self, key: str) -> list[str]:
        """The verdict of claim ``key`` under each selection, in plan order."""
        k = CLAIM_KEYS.index(key)
        return [cs[k].verdict for cs in self.claims]

    def counts(self, key: str) -> dict[str, int]:
        v = self.verdicts(key)
        return {name: v.count(name) for name in CODES if v.count(name)}

    def dependence(self, key: str) -> list[tuple[str, int, int]]:
        """``(reading, groups whose verdict changes with it alone, groups)`` for each varied reading
        on which the verdict depends, the most decisive first."""
        verdicts = self.verdicts(key)
        out = []
        for r in self.plan.varied:
            groups: dict[tuple, set] = {}
            for sel, v in zip(self.plan.selections, verdicts):
                rest = tuple(c for c in sel.choices if c[0] != r)
                groups.setdefault(rest, set()).add(v)
            flips = sum(len(g) > 1 for g in groups.values())
            if flips:
                out.append((r, flips, len(groups)))
        return sorted(out, key=lambda x: (-x[1] / x[2], rd.READINGS.index(rd.reading(x[0]))))

    def by_choice(self, key: str) -> dict[str, dict[str, dict[str, int]]]:
        """``{reading: {choice: {verdict: count}}}`` over the selections with that choice."""
        verdicts = self.verdicts(key)
        out: dict[str, dict[str, dict[str, int]]] = {}
        for r in self.plan.varied:
            for c in rd.reading(r).choices:
                vs = [v for sel, v in zip(self.plan.selections, verdicts) if dict(sel.choices)[r] == c.name]
                out.setdefault(r, {})[c.name] = {name: vs.count(name) for name in CODES if vs.count(name)}
        return out

    def sentence(self, key: str) -> str:
        """``"REPRODUCED under 96 of 192 readings (NOT REPRODUCED 96); depends on baseline (96 of 96)"``."""
        return summary_sentence(self.counts(key), [list(d) for d in self.dependence(key)], len(self.plan.selections))

    # -- output --------------------------------------------------------------------------------

    def to_json(self, command: str = "") -> dict:
        """The record of the study: settings, readings, per selection the verdicts and the values,
        per claim the counts, dependence and per-choice counts, the learned model, the timing."""
        default = rd.DEFAULT
        sels = []
        for sel, claims, members in zip(self.plan.selections, self.claims, self.plan.members):
            learned = self.outcomes[members["arnn_dist"]]
            sels.append({"label": sel.label, "choices": dict(sel.choices),
                         "verdicts": {c.key: c.verdict for c in claims},
                         "claims": {c.key: {"values": _rounded(c.to_json()["values"]), "holds": list(c.holds)}
                                    for c in claims},
                         "startup_peak": _rounded([m.peak_torque for m in learned.summary.metrics])
                         if learned.summary else None,
                         "learned_model": _rounded(learned.learned),
                         "errors": sorted({self.outcomes[j].loop for j in members.values() if self.outcomes[j].error}),
                         "diverged": sorted({self.outcomes[j].loop for j in members.values()
                                             if self.outcomes[j].divergence})})
        series = None
        if default in self.plan.selections:
            series = _rounded(self.outcomes[self.plan.members[self.plan.selections.index(default)]["arnn_dist"]].series)
        first = self.claims[0]
        return strict_json.clean({
            "schema": SCHEMA, "command": command, "version": _version(),
            "settings": {"t_stop": self.t_stop, "h": self.h, "scheme": self.plan.runs[0].scheme},
            "readings": [{"name": r.name, "question": r.question, "paper": r.paper,
                          "choices": [{"name": c.name, "label": c.label, "assignments": list(c.assignments),
                                       "evidence": c.evidence} for c in r.choices]} for r in rd.READINGS],
            "varied": list(self.plan.varied),
            "claims": [{"key": c.key, "claim": c.claim, "metric": c.metric, "counts": self.counts(c.key),
                        "sentence": self.sentence(c.key),
                        "dependence": [list(d) for d in self.dependence(c.key)],
                        "by_choice": self.by_choice(c.key)} for c in first],
            "selections": sels,
            "default_series": series,
            "timing": self.timing,
        })

    def summary(self, width: int | None = None) -> str:
        """Per claim its sentence; then per choice of each varied reading how often each claim holds."""
        n = len(self.plan.selections)
        lines = [wrap(f"== the paper's claims under {n} readings ({', '.join(self.plan.varied) or 'none'} varied; "
                      f"t_stop = {self.t_stop:g} s, h = {self.h:g} s) ==", width)]
        for c in self.claims[0]:
            lines.append(wrap(f"* {c.claim}: {self.sentence(c.key)}", width))
        if self.plan.varied:
            lines += ["", wrap("reproduced (+ partly) per choice, out of the readings with it:", width),
                      self._choice_table()]
        diverged = self.diverged()
        if diverged:
            lines += ["", wrap(diverged, width)]
        errors = sorted({o.loop for o in self.outcomes if o.error})
        if errors:
            lines.append(wrap(f"runs that failed (their claims not evaluated): {', '.join(errors)}", width))
        return "\n".join(lines)

    def diverged(self) -> str:
        """Which runs diverged at the study's step, under which readings (``""``: none did)."""
        runs = [i for i, o in enumerate(self.outcomes) if o.divergence]
        if not runs:
            return ""
        sels = [sel for sel, members in zip(self.plan.selections, self.plan.members)
                if any(j in runs for j in members.values())]
        common = set(sels[0].choices).intersection(*(set(s.choices) for s in sels[1:]))
        shared = " ".join(f"{r}={c}" for r, c in sels[0].choices if (r, c) in common and r in self.plan.varied)
        loops = sorted({self.outcomes[i].loop for i in runs})
        return (f"diverged at h = {self.h:g} s: {len(runs)} runs ({', '.join(loops)}) under {len(sels)} readings"
                + (f", all with {shared}" if shared else "")
                + ": their claims are NOT REPRODUCED at this step (the law's stable step is smaller under them; "
                  "rerun with a smaller --h)")

    def _choice_table(self) -> str:
        head = ["choice"] + list(CLAIM_KEYS)
        rows = []
        for r in self.plan.varied:
            for c in rd.reading(r).choices:
                cells = [f"{r}={c.name}"]
                for key in CLAIM_KEYS:
                    counts = self.by_choice(key)[r][c.name]
                    total = sum(counts.values())
                    cells.append(f"{counts.get('reproduced', 0)}+{counts.get('partly', 0)}/{total}")
                rows.append(cells)
        widths = [max(len(x) for x in col) for col in zip(head, *rows)]
        fmt = lambda cells: "  ".join(x.ljust(w) if i == 0 else x.rjust(w)  # noqa: E731
                                      for i, (x, w) in enumerate(zip(cells, widths)))
        return "\n".join([fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in rows])

    def grid(self, width: int | None = None) -> str:
        """One line per selection: its choices and a verdict code per claim (``R``, ``P``, ``N``, ``-``).

        ``width=None``: each line also carries the claims' metric values (the layout of
        ``sensitivity.txt``); a width the full headers do not fit in gets the short ones of
        :data:`SHORT`, explained in a legend line.
        """
        names = [r.name for r in rd.READINGS]
        rows = []
        for sel, claims in zip(self.plan.selections, self.claims):
            cells = [dict(sel.choices)[r] for r in names] + [CODES[c.verdict] for c in claims]
            if width is None:
                cells.append("; ".join(f"{c.key}: " + ", ".join(f"{k} " + " ".join(short_number(x) for x in v)
                                                               for k, v in c.values.items()) for c in claims))
            rows.append(cells)
        legend = "R reproduced, P partly, N not reproduced, - not evaluated"
        head = names + list(CLAIM_KEYS) + (["values"] if width is None else [])
        table = _columns(head, rows)
        if width is not None and max(len(x) for x in table) > width:
            table = _columns([SHORT.get(h, h) for h in head], rows)
            legend += "; " + ", ".join(f"{SHORT[h]}: {h}" for h in head if SHORT.get(h, h) != h)
        return "\n".join([wrap(legend, width)] + table)

    def values_table(self, width: int | None = None) -> str:
        """Per selection, per claim: its verdict, detail and metric values (the layout of ``sensitivity.txt``
        for ``width=None``; blocks wrapped to ``width`` otherwise)."""
        from cosim.experiments.claims import format_claims

        out = []
        for sel, claims in zip(self.plan.selections, self.claims):
            out += [wrap(f"-- {sel.label} --", width), format_claims(claims, width), ""]
        return "\n".join(out)

    def save(self, out: Path, figures: bool = True, command: str = "") -> dict[str, Path]:
        """``sensitivity.json`` (the record), ``sensitivity.txt`` (summary, grid, values), figures."""
        written = {}
        text = "\n\n".join([self.summary(None), self.grid(None), self.values_table(None)]) + "\n"
        written["sensitivity.txt"] = atomic_write_text(out / "sensitivity.txt", text)
        record = self.to_json(command)
        written[RECORD_NAME] = atomic_write_text(out / RECORD_NAME, strict_json.dumps(record, indent=None))
        from cosim.experiments.sensitivity_record import summary_record

        summary = strict_json.dumps(summary_record(record), indent=None)
        written[SUMMARY_NAME] = atomic_write_text(out / SUMMARY_NAME, summary)
        if figures:
            from cosim.experiments.sensitivity_plots import study_figures

            for p in study_figures(self.to_json(command), out / "figures"):
                written[f"figures/{p.name}"] = p
        return written


#: Short column headers of the grid for a narrow terminal.
SHORT = {"width": "d", "lambda2": "L2", "baseline": "base", "converge": "conv", "faster": "fast",
         "smoother": "smth", "variation": "var", "disturbance": "dist"}


def _columns(head: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """``head`` and ``rows`` as left-aligned columns two spaces apart, with a rule under the head."""
    widths = [max(len(x) for x in col) for col in zip(head, *rows)]

    def fmt(cells):
        return "  ".join(x.ljust(w) for x, w in zip(cells, widths)).rstrip()

    return [fmt(head), fmt(["-" * w for w in widths])] + [fmt(r) for r in rows]


#: Significant digits of the record's metric values: beyond the four the tables print.
DIGITS = 6


def _rounded(obj):
    """``obj`` with every float to :data:`DIGITS` significant digits (non-finite kept for strict JSON)."""
    if isinstance(obj, float):
        return float(f"{obj:.{DIGITS}g}") if math.isfinite(obj) else obj
    if isinstance(obj, Mapping):
        return {k: _rounded(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_rounded(v) for v in obj]
    return obj


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("arnn-cosim")
    except metadata.PackageNotFoundError:
        return "unknown"


def short_number(x: float) -> str:
    """``x`` to three significant digits, ``"-"`` for a missing or non-finite value."""
    return f"{x:.3g}" if isinstance(x, (int, float)) and math.isfinite(x) else "-"


def summary_sentence(counts: Mapping[str, int], dependence: Sequence[Sequence], n: int) -> str:
    """The one-line verdict of a claim over ``n`` selections (module docstring)."""
    order = sorted(counts, key=lambda v: -counts[v])
    main = order[0] if order else "not evaluated"
    text = f"{main.upper()} under {counts.get(main, 0)} of {n} readings"
    rest = [f"{v.upper()} {counts[v]}" for v in order[1:]]
    if rest:
        text += f" ({', '.join(rest)})"
    if dependence:
        text += "; depends on " + ", ".join(f"{r} ({f} of {g})" for r, f, g in dependence)
    else:
        text += "; the same under every reading tried"
    return text
