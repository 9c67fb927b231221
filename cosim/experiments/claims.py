"""The paper's claims, each tested by a stated metric on the scenario runs, with a verdict.

Figure 4 of the paper compares the ARNN with "RBFNN [3]" and the text claims that the ARNN's
errors converge, and faster than the RBFNN's, that its control force is smoother with smaller
oscillation, and that it is robust "under parameter variation and when the external
disturbance".  The paper gives no numbers, so each claim is turned into a comparison of this
project's metrics (:mod:`cosim.experiments.metrics`), per joint:

================================  ============================================================  ==========
claim                             metric and test                                               runs
================================  ============================================================  ==========
tracking errors converge          convergence time into the band ``e_band`` is defined          fig4, fig5
                                  (finite) on every joint of every ARNN run
ARNN converges faster than RBFNN  ARNN's convergence time < RBFNN's, per joint                  fig4
ARNN's control force is smoother  chattering (TV(tau)/s, every step after the transient)        fig4
with smaller oscillation          < RBFNN's and peak ``|tau|`` after the transient <= RBFNN's,
                                  per joint
robust under parameter variation  the ARNN's RMS error over the variation (t >= 5 s for         payload,
                                  the payload step, after the transient for the +30 %           mismatch,
                                  plant) is below the RBFNN's, per joint and variation;         fig4
                                  the growth over the nominal run's same window is
                                  reported beside it
robust under the disturbance      the ARNN's RMS error after the transient with the             fig4, fig5
                                  disturbance is below the RBFNN's with it, per joint;
                                  the ratio to the ARNN without it is reported
================================  ============================================================  ==========

Verdict: ``"reproduced"`` when the test holds on every joint (and variation), ``"partly"`` when it
holds on some, ``"not reproduced"`` when on none, ``"not evaluated"`` when a run it needs was not
part of the campaign (the message names the scenario to add) or the runs end before the payload
step.

A verdict is a fact about one *reading* of the paper (:mod:`cosim.experiments.readings`: the RBF
width, xi, lambda_q2, the rates, the printed rows, the link model, the baseline's settings), not
about the paper: :func:`format_claims` states the reading the runs used, and, from a record of
the sensitivity study (:mod:`cosim.experiments.sensitivity`, ``arnn-cosim claims``), under how
many of the defensible readings each claim holds and which readings reproduce a claim that this
reading does not.

The tests read each run through a :class:`RunSummary` (its metrics per joint and its RMS errors
over the windows the claims use), so that the sensitivity study's worker processes send back a
few numbers per run instead of the run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from cosim.experiments.metrics import JointMetrics, run_metrics, tracking_error
from cosim.experiments.scenarios import PAYLOAD_STEP, SCENARIOS
from cosim.experiments.text import wrap

VERDICTS = ("reproduced", "partly", "not reproduced", "not evaluated")
#: Short names of the claims, in the table's order (the sensitivity table's columns).
CLAIM_KEYS = ("converge", "faster", "smoother", "variation", "disturbance")
#: The scenarios and runs the claims read.
CLAIM_SCENARIOS = ("fig4", "fig5", "payload", "mismatch")
CLAIM_RUNS = ("arnn_dist", "rbfnn_dist", "arnn_nodist", "arnn_payload", "rbfnn_payload", "arnn_mismatch",
              "rbfnn_mismatch")


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, the metric that tests it, the measured values and the verdict.

    ``values`` maps a row label (a controller, or a controller and a variation) to one number per
    joint; ``holds`` says per test (joint, or joint and variation) whether the claim held.
    """

    claim: str
    metric: str
    values: Mapping[str, Sequence[float]]
    holds: Sequence[bool]
    verdict: str
    detail: str = ""
    needs: Sequence[str] = field(default_factory=tuple)
    key: str = ""

    def to_json(self) -> dict:
        return {"key": self.key, "claim": self.claim, "metric": self.metric, "verdict": self.verdict,
                "detail": self.detail,
                "values": {k: [None if not math.isfinite(x) else x for x in v] for k, v in self.values.items()},
                "holds": list(self.holds), "needs": list(self.needs)}


def _verdict(holds: Sequence[bool]) -> str:
    if not holds:
        return "not evaluated"
    if all(holds):
        return "reproduced"
    return "partly" if any(holds) else "not reproduced"


def _missing(claim: str, metric: str, needs: Sequence[str], key: str) -> Claim:
    return Claim(claim, metric, {}, (), "not evaluated",
                 f"needs the runs of scenario(s) {', '.join(needs)}: add them to --scenarios", tuple(needs), key)


def window_rms_error(result, joint: int, t_from: float) -> float:
    """RMS tracking error of ``joint`` over ``t >= t_from`` (rad)."""
    e = tracking_error(result, joint)
    sel = result.time >= t_from - 1e-12
    return float(np.sqrt(np.mean(e[sel] ** 2))) if sel.any() and not result.diverged else math.nan


@dataclass(frozen=True)
class RunSummary:
    """What the claims' tests read of one run.

    Attributes
    ----------
    metrics
        :class:`~cosim.experiments.metrics.JointMetrics` per joint (the scenario's transient and band).
    windows
        ``(t_from, RMS error per joint over t >= t_from)`` pairs (:func:`window_rms_error`).
    t_last
        The run's last recorded time (s).
    """

    metrics: tuple[JointMetrics, ...]
    windows: tuple[tuple[float, tuple[float, ...]], ...]
    t_last: float

    def window(self, t_from: float) -> list[float]:
        """The RMS errors per joint over ``t >= t_from``."""
        for t, values in self.windows:
            if abs(t - t_from) <= 1e-9:
                return list(values)
        raise KeyError(f"no window from t = {t_from:g} s in this run's summary")

    def to_json(self) -> dict:
        from dataclasses import asdict

        return {"metrics": [asdict(m) for m in self.metrics], "windows": [[t, list(v)] for t, v in self.windows],
                "t_last": self.t_last}

    @classmethod
    def from_json(cls, d: Mapping) -> RunSummary:
        nan = math.nan
        metrics = tuple(JointMetrics(**{k: (nan if v is None and k not in ("diverged_at",) else v)
                                        for k, v in m.items()}) for m in d["metrics"])
        return cls(metrics, tuple((float(t), tuple(nan if x is None else float(x) for x in v))
                                  for t, v in d["windows"]), float(d["t_last"]))


def summarise(result, key: str, scenario) -> RunSummary:
    """The :class:`RunSummary` of ``result`` with ``scenario``'s transient, band and joints, its
    windows from the transient and from the payload step."""
    n = scenario.n_joints
    metrics = tuple(run_metrics(result, key, n, scenario.transient, e_band=scenario.e_band))
    windows = tuple((t, tuple(window_rms_error(result, j, t) for j in range(1, n + 1)))
                    for t in dict.fromkeys((scenario.transient, PAYLOAD_STEP[0])))
    return RunSummary(metrics, windows, float(result.time[-1]) if len(result.time) else math.nan)


#: The scenario whose settings (transient, band) each claim run is summarised with.
RUN_SCENARIO = {"arnn_dist": "fig4", "rbfnn_dist": "fig4", "arnn_nodist": "fig5", "arnn_payload": "payload",
                "rbfnn_payload": "payload", "arnn_mismatch": "mismatch", "rbfnn_mismatch": "mismatch"}


@dataclass(frozen=True)
class _Runs:
    """The runs of a campaign as the claim tests read them: run key -> :class:`RunSummary`."""

    summaries: Mapping[str, RunSummary]
    transient: float

    def have(self, *keys: str) -> bool:
        return all(k in self.summaries for k in keys)

    def metrics(self, key: str) -> tuple[JointMetrics, ...]:
        return self.summaries[key].metrics


def evaluate(results: Mapping[str, object], scenarios: Mapping[str, object]) -> list[Claim]:
    """The claims on the runs of a campaign, in the order of the module docstring's table.

    Parameters
    ----------
    results
        Run key -> :class:`~cosim.results.result.SimulationResult`.
    scenarios
        Scenario name -> :class:`~cosim.experiments.scenarios.Scenario` of the campaign (their
        transient, band and joints apply; a scenario not given has its defaults).
    """
    summaries = {k: summarise(results[k], k, scenarios.get(s, SCENARIOS[s]))
                 for k, s in RUN_SCENARIO.items() if k in results}
    return evaluate_summaries(summaries, scenarios.get("fig4", SCENARIOS["fig4"]).transient)


def evaluate_summaries(summaries: Mapping[str, RunSummary], transient: float = SCENARIOS["fig4"].transient
                       ) -> list[Claim]:
    """The claims on run summaries (run key -> :class:`RunSummary`); ``transient`` (s) starts the
    window of the ``mismatch`` variation."""
    runs = _Runs(summaries, transient)
    return [test(runs) for test in CLAIM_TESTS]


def _converge(runs: _Runs) -> Claim:
    claim, metric = "tracking errors converge", f"convergence time into |e| <= {SCENARIOS['fig4'].e_band:g} rad (s)"
    if not runs.have("arnn_dist", "arnn_nodist"):
        return _missing(claim, metric, ("fig4", "fig5"), "converge")
    values = {"ARNN": [m.convergence_time for m in runs.metrics("arnn_dist")],
              "ARNN without disturbance": [m.convergence_time for m in runs.metrics("arnn_nodist")]}
    holds = [math.isfinite(x) for v in values.values() for x in v]
    return Claim(claim, metric, values, holds, _verdict(holds),
                 "finite on every joint of both ARNN runs" if all(holds) else "some joint never stays inside the band",
                 key="converge")


def _faster(runs: _Runs) -> Claim:
    claim, metric = "the ARNN converges faster than the RBFNN", "convergence time (s), ARNN < RBFNN"
    if not runs.have("arnn_dist", "rbfnn_dist"):
        return _missing(claim, metric, ("fig4",), "faster")
    a = [m.convergence_time for m in runs.metrics("arnn_dist")]
    r = [m.convergence_time for m in runs.metrics("rbfnn_dist")]
    holds = [math.isfinite(x) and (not math.isfinite(y) or x < y) for x, y in zip(a, r)]
    return Claim(claim, metric, {"ARNN": a, "RBFNN [3]": r}, holds, _verdict(holds), _joints_text(holds),
                 key="faster")


def _smoother(runs: _Runs) -> Claim:
    claim = "the ARNN's control force is smoother, with smaller oscillation"
    metric = "TV(tau)/s and peak |tau| after the transient (every step), ARNN <= RBFNN"
    if not runs.have("arnn_dist", "rbfnn_dist"):
        return _missing(claim, metric, ("fig4",), "smoother")
    am, rm = runs.metrics("arnn_dist"), runs.metrics("rbfnn_dist")
    holds = [x.chattering_after < y.chattering_after and x.peak_torque_after <= y.peak_torque_after
             for x, y in zip(am, rm)]
    values = {"ARNN TV/s": [m.chattering_after for m in am], "RBFNN [3] TV/s": [m.chattering_after for m in rm],
              "ARNN peak": [m.peak_torque_after for m in am], "RBFNN [3] peak": [m.peak_torque_after for m in rm]}
    return Claim(claim, metric, values, holds, _verdict(holds), _joints_text(holds), key="smoother")


def _variation(runs: _Runs) -> Claim:
    claim = "robust under parameter variation"
    metric = "RMS e over the variation (rad), ARNN < RBFNN; growth over the nominal run's same window"
    needed = ("arnn_dist", "rbfnn_dist", "arnn_payload", "rbfnn_payload", "arnn_mismatch", "rbfnn_mismatch")
    if not runs.have(*needed):
        return _missing(claim, metric, ("fig4", "payload", "mismatch"), "variation")
    values, holds, grew_less, notes = {}, [], 0, []
    for var, t_from in (("payload", PAYLOAD_STEP[0]), ("mismatch", runs.transient)):
        if runs.summaries[f"arnn_{var}"].t_last <= t_from:
            notes.append(f"the {var} runs end at t = {runs.summaries[f'arnn_{var}'].t_last:g} s, before "
                         f"its window from {t_from:g} s")
            continue
        err = {who: runs.summaries[f"{who}_{var}"].window(t_from) for who in ("arnn", "rbfnn")}
        growth = {who: [e / n for e, n in zip(err[who], runs.summaries[f"{who}_dist"].window(t_from))]
                  for who in ("arnn", "rbfnn")}
        values[f"ARNN, {var}"] = err["arnn"]
        values[f"RBFNN [3], {var}"] = err["rbfnn"]
        values[f"ARNN growth, {var}"] = growth["arnn"]
        values[f"RBFNN [3] growth, {var}"] = growth["rbfnn"]
        holds += [math.isfinite(a) and (not math.isfinite(b) or a < b) for a, b in zip(err["arnn"], err["rbfnn"])]
        grew_less += sum(a <= b for a, b in zip(growth["arnn"], growth["rbfnn"]))
    detail = (f"the ARNN's error is the smaller in {sum(holds)} of {len(holds)} (joint, variation) pairs; "
              f"it grows the less in {grew_less} of {len(holds)}") if holds else "no variation window in the runs"
    return Claim(claim, metric, values, holds, _verdict(holds), "; ".join([detail, *notes]), key="variation")


def _disturbance(runs: _Runs) -> Claim:
    claim = "robust under the external disturbance"
    metric = "RMS e after the transient (rad), ARNN < RBFNN with the disturbance; ARNN with / without"
    if not runs.have("arnn_dist", "rbfnn_dist", "arnn_nodist"):
        return _missing(claim, metric, ("fig4", "fig5"), "disturbance")
    a = [m.rms_error_after for m in runs.metrics("arnn_dist")]
    r = [m.rms_error_after for m in runs.metrics("rbfnn_dist")]
    a0 = [m.rms_error_after for m in runs.metrics("arnn_nodist")]
    holds = [math.isfinite(x) and (not math.isfinite(y) or x < y) for x, y in zip(a, r)]
    ratio = [x / y if y else math.nan for x, y in zip(a, a0)]
    return Claim(claim, metric, {"ARNN": a, "RBFNN [3]": r, "ARNN with / without": ratio}, holds,
                 _verdict(holds), _joints_text(holds), key="disturbance")


#: The claims' tests, one function of the campaign's runs each, in the table's order.
CLAIM_TESTS = (_converge, _faster, _smoother, _variation, _disturbance)


def _joints_text(holds: Sequence[bool]) -> str:
    return "holds on joints " + (", ".join(str(j) for j, h in enumerate(holds, 1) if h) or "none") + \
        f" of {len(holds)}"


@dataclass(frozen=True)
class ClaimsContext:
    """What a claims table says besides its verdicts: the reading its runs used, and the record of
    the sensitivity study (:func:`cosim.experiments.sensitivity_record.reading_context` makes one).

    Attributes
    ----------
    reading
        The choices of :mod:`cosim.experiments.readings` the runs used, as text (``"d = 1, xi = 0.5, ..."``).
    choices
        The same, ``{reading: choice}``.
    record
        Where the sensitivity record is, with its settings; ``""``: there is none.
    notes
        Claim key -> what the record says of it (``""`` without a record).
    """

    reading: str
    choices: Mapping[str, str]
    record: str
    notes: Mapping[str, str]

    def to_json(self) -> dict:
        return {"reading": self.reading, "choices": dict(self.choices), "record": self.record,
                "notes": dict(self.notes)}


#: What a claims table says when no sensitivity record exists.
NO_RECORD = ("the verdicts under the other readings: run 'arnn-cosim claims' (the readings and their evidence: "
             "docs/paper.md, 'What each verdict depends on')")


def format_claims(claims: Sequence[Claim], width: int | None = None, context: ClaimsContext | None = None) -> str:
    """The claims table as text: per claim its verdict, metric and the values per joint.

    ``width``: the prose is wrapped to it, and a value line too long for it puts its label on a
    line of its own (``None``: every claim's lines whole, the layout of ``claims.txt``).
    ``context``: the reading the verdicts are for heads the table, and each claim says what the
    sensitivity record finds under the other readings (or where to find out).
    """
    lines = []
    if context is not None:
        lines.append(wrap(f"reading: {context.reading or 'the project defaults'} "
                          "(docs/paper.md; every verdict below is for this reading)", width))
        lines.append(wrap(f"other readings: {context.record}" if context.record else NO_RECORD, width))
    for c in claims:
        lines.append(wrap(f"* {c.claim}: {c.verdict.upper()} ({c.detail})", width))
        if context is not None and context.notes.get(c.key):
            lines.append(wrap(f"    under the other readings: {context.notes[c.key]}", width))
        lines.append(wrap(f"    metric: {c.metric}", width, indent="        "))
        for label, vals in c.values.items():
            cells = "  ".join(f"{x:10.4g}" if math.isfinite(x) else f"{'-':>10}" for x in vals)
            line = f"    {label:<28} {cells}"
            if width is not None and len(line) > width:
                line = f"    {label}\n{wrap('      ' + cells.strip(), width, indent='')}"
            lines.append(line)
    return "\n".join(lines)
