"""The claims table: each claim's test on synthetic runs whose metrics are known by construction."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.experiments.claims import evaluate, format_claims
from cosim.experiments.scenarios import SCENARIOS
from cosim.results.result import SimulationResult

T = np.arange(0.0, 10.0 + 1e-9, 1e-3)


def fake(decay: list[float], steady: list[float], tv: list[float], peak: list[float], bump_after=None):
    """A 3-joint run: e_i = 0.1 exp(-t/decay_i) + steady_i sin(3t) (+ bump after a time)."""
    sig, window = {}, {}
    for i in range(3):
        e = 0.1 * np.exp(-T / decay[i]) + steady[i] * np.sin(3 * T)
        if bump_after is not None:
            e = e + np.where(T >= bump_after[0], bump_after[1] * np.sin(3 * T), 0.0)
        sig[f"controller.q_d[{i + 1}]"] = np.sin(T)
        sig[f"plant.q[{i + 1}]"] = np.sin(T) - e
        sig[f"controller.tau[{i + 1}]"] = np.full_like(T, 10.0)
        window[f"plant.tau[{i + 1}]"] = {"total_variation": tv[i] * 8.0, "rms": 10.0, "max_abs": peak[i],
                                         "max_abs_run": 1e3}
    meta = {"h": 1e-3, "window": {"t_from": 2.0, "n_samples": 8001, "signals": window}}
    return SimulationResult(T, sig, metadata=meta)


def campaign(arnn_fast=(True, True, True)):
    fast, slow = 0.01, 0.2
    arnn = fake([fast if f else slow for f in arnn_fast], [0.002] * 3, [50.0] * 3, [20.0] * 3)
    rbfnn = fake([0.1] * 3, [0.004] * 3, [40.0, 60.0, 40.0], [30.0] * 3)
    return {
        "arnn_dist": arnn, "rbfnn_dist": rbfnn,
        "arnn_nodist": fake([fast] * 3, [0.0015] * 3, [50.0] * 3, [20.0] * 3),
        "arnn_payload": fake([fast] * 3, [0.002] * 3, [50.0] * 3, [20.0] * 3, bump_after=(5.0, 0.001)),
        "rbfnn_payload": fake([0.1] * 3, [0.004] * 3, [40.0] * 3, [30.0] * 3, bump_after=(5.0, 0.001)),
        "arnn_mismatch": fake([fast] * 3, [0.0025] * 3, [50.0] * 3, [20.0] * 3),
        "rbfnn_mismatch": fake([0.1] * 3, [0.005] * 3, [40.0] * 3, [30.0] * 3),
    }


def by_claim(claims):
    return {c.claim: c for c in claims}


def test_verdicts_follow_the_per_joint_tests():
    c = by_claim(evaluate(campaign(), SCENARIOS))
    assert c["tracking errors converge"].verdict == "reproduced"
    assert c["the ARNN converges faster than the RBFNN"].verdict == "reproduced"
    # chattering: 50 vs 40, 60, 40 N m/s per joint -> smoother on joint 2 only
    smoother = c["the ARNN's control force is smoother, with smaller oscillation"]
    assert smoother.verdict == "partly" and list(smoother.holds) == [False, True, False]
    assert c["robust under parameter variation"].verdict == "reproduced"
    assert c["robust under the external disturbance"].verdict == "reproduced"
    slower = by_claim(evaluate(campaign(arnn_fast=(False, False, False)), SCENARIOS))
    assert slower["the ARNN converges faster than the RBFNN"].verdict == "not reproduced"


def test_missing_runs_are_not_evaluated_and_say_what_to_add():
    runs = {k: v for k, v in campaign().items() if "payload" not in k}
    claim = by_claim(evaluate(runs, SCENARIOS))["robust under parameter variation"]
    assert claim.verdict == "not evaluated" and "payload" in claim.detail and "--scenarios" in claim.detail


def test_claims_are_strict_json_and_printable():
    claims = evaluate(campaign(), SCENARIOS)

    def refuse(name):
        raise ValueError(name)

    from cosim.results import strict_json

    json.loads(strict_json.dumps([c.to_json() for c in claims]), parse_constant=refuse)
    text = format_claims(claims)
    assert text.count("* ") == 5 and "REPRODUCED" in text


def test_a_payload_step_after_the_runs_end_is_not_evaluated():
    """Runs stopped before the payload step (5 s) say so; the mismatch pairs are still tested."""
    from cosim.experiments.claims import RunSummary, evaluate_summaries, summarise

    short = {k: summarise(v, k, SCENARIOS["fig4"]) for k, v in campaign().items()}
    cut = {k: RunSummary(s.metrics, s.windows, 4.0) for k, s in short.items()}
    claim = by_claim(evaluate_summaries(cut))["robust under parameter variation"]
    assert claim.verdict == "reproduced" and len(claim.holds) == 3
    assert "the payload runs end at t = 4 s, before its window from 5 s" in claim.detail
    assert not any(label.endswith("payload") for label in claim.values)


def test_run_summaries_survive_json():
    from cosim.experiments.claims import RunSummary, evaluate_summaries, summarise
    from cosim.results import strict_json

    summaries = {k: summarise(v, k, SCENARIOS["fig4"]) for k, v in campaign().items()}
    back = {k: RunSummary.from_json(json.loads(strict_json.dumps(s.to_json()))) for k, s in summaries.items()}
    assert [c.to_json() for c in evaluate_summaries(back)] == [c.to_json() for c in evaluate(campaign(), SCENARIOS)]
    assert [c.key for c in evaluate_summaries(back)] == ["converge", "faster", "smoother", "variation", "disturbance"]


def test_the_matched_start_removes_the_start_up_peak(paper_fmus):
    """The paper's q(0) != q_d(0), qd(0) != qd_d(0) drive the weight law to a start-up torque of
    about 5e4 N m within milliseconds; started on the reference, the ARNN asks for the torques of
    tracking only (87, 34, 7.8 N m over 10 s, docs/paper.md)."""
    from cosim.experiments.experiment import run_cosim
    from cosim.experiments.metrics import run_metrics
    from cosim.experiments.scenarios import ARNN_DIST, ARNN_MATCHED

    sc = SCENARIOS["matched"]
    assert [r.key for r in sc.runs] == ["arnn_dist", "arnn_matched", "rbfnn_matched"]
    peaks = {}
    for loop in (ARNN_DIST, ARNN_MATCHED):
        res = run_cosim(loop, sc, paper_fmus, t_stop=0.05, progress=False)
        peaks[loop.key] = [m.peak_torque for m in run_metrics(res, loop.key, 3, 0.025)]
    assert peaks["arnn_dist"][0] > 4e4 and peaks["arnn_dist"][1] > 1e4
    assert max(peaks["arnn_matched"]) < 100
