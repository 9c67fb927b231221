"""``arnn-cosim sweep --controllers arnn-servo --schemes gauss-seidel`` against an independent bisection.

The independent reference uses none of the study's machinery (no runner, no stable set, no
search): plain :class:`~cosim.master.cosimulation.CoSimulation` runs of the FMUs for 10 s (rounded
up to whole steps, as the study does), every step recorded and no statistics window, so the
verdict (:func:`cosim.studies.verdict.judge`, the same thresholds) reads the torque at every step
from the rows themselves rather than from the master's every-step counts.

The servo ARNN blends its reference in from the start state over ``blend_time`` = 1.5 s, so the
verdict judges it from 1.5 s on, ``max(t_settle, blend_time)``, not from the default ``t_settle``
of 1 s.  That matters: at 2 ms the error to ``q_d`` peaks at 0.0504 rad near 1.45 s, inside the
blend, where the controller by design tracks the blend and not the paper's trajectory; judged
from 1 s the run would be ``tracking-lost``, judged from 1.5 s its error
is 0.038 rad and it is stable (checked below).  With that settle time, measured with these FMUs
over 0.5-8 ms at 16 samples per octave, every step up to 2.28 ms is stable and every one from
2.38 ms to 8 ms is ``saturated`` (a torque at its limit at more than 1 % of the steps after 1.5 s:
5 % at 2.38 ms, 54 % at 4 ms): the saturation criterion, not the tracking one, ends stability.
So the reference bisects the step geometrically from a stable 2 ms to a saturated 2.6 ms (both
checked) to 0.1 %.  The study's guaranteed limit must be within 1 % of it, and the study must
report the whole region above it as not stable, with the reason (at the limits).
"""

from __future__ import annotations

import json
import math

import pytest

from cosim.commands.cli import main
from cosim.experiments.experiment import model_spec
from cosim.experiments.scenarios import ARNN_SERVO
from cosim.master.cosimulation import CoSimulation
from cosim.studies.verdict import Thresholds, actuator_limits, blend_in_time, judge

from tests.shared_fmus import build_test_fmu
from tests.sweep.conftest import PAPER_CACHE

N = 3
RECORD = ([f"plant.{b}[{i}]" for b in ("q", "qd", "tau") for i in range(1, N + 1)]
          + [f"controller.{b}[{i}]" for b in ("tau", "q_d") for i in range(1, N + 1)])


@pytest.fixture(scope="module")
def fmus(paper_fmus):
    return {**paper_fmus, "ARNNServoController": build_test_fmu(model_spec("ARNNServoController"))}


def independent_run(fmus, h: float):
    """A plain 10 s co-simulation of the servo loop at ``h``, every step recorded."""
    files = {inst: fmus[ident] for inst, ident in ARNN_SERVO.members().items()}
    with CoSimulation(files, ARNN_SERVO.connections(), ARNN_SERVO.parameters()) as sim:
        res = sim.run(h=h, t_stop=math.ceil(10.0 / h - 1e-9) * h, record=RECORD, bound=1e6, progress=False)
    assert "window" not in res.metadata  # judged from the recorded rows, every step
    return res


def independent_verdict(fmus, h: float, blend: float | None = None):
    """The verdict of :func:`independent_run` at ``h``, judged after the loop's blend-in (or after
    ``blend`` s when given)."""
    controller = ARNN_SERVO.parameters()["controller"]
    limits = actuator_limits(controller, N)
    assert limits == (150.0, 60.0, 20.0)
    return judge(independent_run(fmus, h), N, Thresholds(), limits,
                 blend_in_time(controller) if blend is None else blend)


def independent_limit(fmus, lo: float = 2.0e-3, hi: float = 2.6e-3, rtol: float = 1e-3) -> tuple[float, float]:
    assert independent_verdict(fmus, lo).label == "stable"
    assert independent_verdict(fmus, hi).label == "saturated"
    while hi / lo - 1 > rtol:
        mid = math.sqrt(lo * hi)
        if independent_verdict(fmus, mid).stable:
            lo = mid
        else:
            hi = mid
    return lo, hi


def test_the_servo_loop_is_judged_after_its_blend_in(fmus):
    assert blend_in_time(ARNN_SERVO.parameters()["controller"]) == 1.5
    for h in (1e-3, 2e-3):  # the design step and the step the default t_settle alone would call lost
        v = independent_verdict(fmus, h)
        assert v.t_settle == 1.5 and v.label == "stable", (h, v)
    # judged from t_settle = 1 s, inside the blend, the 2 ms run's error to q_d exceeds e_tol there
    early = independent_verdict(fmus, 2e-3, blend=0.0)
    assert early.t_settle == 1.0 and not early["tracking"].passed, early
    assert independent_verdict(fmus, 2e-3)["tracking"].value < early["tracking"].value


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
    assert group["t_settle"] == 1.5 and all(r["t_settle"] == 1.5 for r in json.loads(
        (out / "table.json").read_text())["rows"])
    assert "saturated" in (out / "summary.txt").read_text()
