"""``arnn-cosim sweep --controllers arnn-servo --schemes gauss-seidel`` against an independent bisection.

The independent reference uses none of the study's machinery (no runner, no stable set, no
search): plain :class:`~cosim.master.cosimulation.CoSimulation` runs of the FMUs for 10 s (rounded
up to whole steps, as the study does), every step recorded and no statistics window, so the
verdict (:func:`cosim.studies.verdict.judge`, the same thresholds) reads the torque at every step
from the rows themselves rather than from the master's every-step counts.  It bisects the step
geometrically from a stable 2 ms to a saturated 2.6 ms (both checked) to 0.1 %.  The study's
guaranteed limit must be within 1 % of it, and the study must report the whole region above it
as not stable, with the reason (at the limits, or diverged).
"""

from __future__ import annotations

import json
import math

import pytest

from cosim.commands.cli import main
from cosim.experiments.experiment import model_spec
from cosim.experiments.scenarios import ARNN_SERVO
from cosim.master.cosimulation import CoSimulation
from cosim.studies.verdict import Thresholds, actuator_limits, judge

from tests.shared_fmus import build_test_fmu
from tests.sweep.conftest import PAPER_CACHE

N = 3
RECORD = ([f"plant.{b}[{i}]" for b in ("q", "qd", "tau") for i in range(1, N + 1)]
          + [f"controller.{b}[{i}]" for b in ("tau", "q_d") for i in range(1, N + 1)])


@pytest.fixture(scope="module")
def fmus(paper_fmus):
    return {**paper_fmus, "ARNNServoController": build_test_fmu(model_spec("ARNNServoController"))}


def independent_verdict(fmus, h: float) -> str:
    files = {inst: fmus[ident] for inst, ident in ARNN_SERVO.members().items()}
    params = ARNN_SERVO.parameters()
    with CoSimulation(files, ARNN_SERVO.connections(), params) as sim:
        res = sim.run(h=h, t_stop=math.ceil(10.0 / h - 1e-9) * h, record=RECORD, bound=1e6, progress=False)
    limits = actuator_limits(params["controller"], N)
    assert limits == (150.0, 60.0, 20.0)
    verdict = judge(res, N, Thresholds(), limits)
    assert "window" not in res.metadata  # judged from the recorded rows, every step
    return verdict.label


def independent_limit(fmus, lo: float = 2.0e-3, hi: float = 2.6e-3, rtol: float = 1e-3) -> tuple[float, float]:
    assert independent_verdict(fmus, lo) == "stable"
    assert independent_verdict(fmus, hi) == "saturated"
    while hi / lo - 1 > rtol:
        mid = math.sqrt(lo * hi)
        if independent_verdict(fmus, mid) == "stable":
            lo = mid
        else:
            hi = mid
    return lo, hi


def test_sweep_reports_the_independently_bisected_limit(fmus, tmp_path, capsys):
    lo, hi = independent_limit(fmus)
    out = tmp_path / "servo"
    status = main(["sweep", "--controllers", "arnn-servo", "--schemes", "gauss-seidel", "--workers", "2",
                   "--out", str(out), "--fmu-dir", str(PAPER_CACHE), "--no-progress", "--no-figures"])
    text = capsys.readouterr().out
    assert status == 0, text
    (group,) = json.loads((out / "table.json").read_text())["groups"]
    s = group["stable_set"]
    g_lo, g_hi = s["guaranteed"]["h_stable"], s["guaranteed"]["h_unstable"]
    assert g_hi / g_lo - 1 <= 0.01
    h_study, h_independent = math.sqrt(g_lo * g_hi), math.sqrt(lo * hi)
    print(f"figures: servo_gs_independent_lo = {lo:.6g} servo_gs_independent_hi = {hi:.6g} "
          f"servo_gs_sweep_lo = {g_lo:.6g} servo_gs_sweep_hi = {g_hi:.6g}")
    assert abs(h_study / h_independent - 1) <= 0.01, (g_lo, g_hi, lo, hi)
    # the whole region above is reported not stable, with its verdicts; no stable interval above the limit
    assert [iv["hi"] for iv in s["intervals"]] == [g_lo]
    above = s["unstable_above"]
    assert "saturated" in above and above["saturated"][0] == g_hi
    assert all(x["verdict"] != "stable" for x in s["samples"] if x["h"] > g_lo)
    assert "saturated" in (out / "summary.txt").read_text()
