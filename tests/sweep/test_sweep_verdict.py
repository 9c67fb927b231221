"""The verdict of one run (cosim.studies.verdict): every criterion reported, and the rule that combines them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.results.result import Divergence, SimulationResult
from cosim.studies.plan import SweepError
from cosim.studies.verdict import CRITERIA, Thresholds, actuator_limits, blend_in_time, judge

T = np.arange(0.0, 10.0 + 1e-9, 1e-3)
Q_D = np.sin(1.5 * T)


def run(e: np.ndarray, tau: np.ndarray | None = None, window: dict | None = None, divergence=None):
    tau = np.full_like(T, 20.0) if tau is None else tau
    signals = {"controller.q_d[1]": Q_D, "plant.q[1]": Q_D - e, "plant.tau[1]": tau}
    meta = {"h": 1e-3, **({"window": window} if window else {})}
    return SimulationResult(T, signals, divergence=divergence, metadata=meta)


def window(max_abs: float, at_limit: int | None = None, limit: float | None = None, n: int = 9001,
           t_from: float = 1.0) -> dict:
    s = {"max_abs": max_abs, "rms": 20.0, "total_variation": 1.0, "max_abs_run": 5e4}
    if at_limit is not None:
        s.update(at_limit=at_limit, limit=limit)
    return {"t_from": t_from, "n_samples": n, "signals": {"plant.tau[1]": s}}


def test_a_steady_tracking_error_is_stable_and_every_criterion_is_reported():
    e = 0.01 * np.sin(2.0 * T) + 0.004 * np.sin(T)  # varies with the trajectory and the disturbance
    v = judge(run(e), 1)
    assert v.stable and v.label == "stable" and v.failed == ()
    assert [c.name for c in v.criteria] == list(CRITERIA)
    assert v["tracking"].value == pytest.approx(np.max(np.abs(e[T >= 1.0])))
    assert v["torque"].value == pytest.approx(20.0 / 1e3)  # no actuator limits: against tau_max
    assert not v["saturation"].applies
    cols = v.columns()
    assert cols["verdict"] == "stable" and cols["failed"] == "" and cols["time_at_limit"] is None


def test_the_tracking_error_counts_over_the_whole_rest_of_the_run():
    """An error beyond e_tol at t = 2 s and never again: the last quarter alone would call it stable."""
    e = 0.01 * np.sin(2.0 * T)
    e[2000:2100] = 0.08
    v = judge(run(e), 1)
    assert v.label == "tracking-lost" and v["tracking"].value == pytest.approx(0.08)
    # before t_settle it is the start-up's
    assert judge(run(e), 1, Thresholds(t_settle=2.2)).stable


def test_a_slowly_growing_oscillation_is_not_stable():
    """Amplitude 0.004 rad growing at 0.25 /s (a 9.5x growth over 9 s): still inside e_tol = 0.05 rad at
    the end, so the tolerance alone would call it stable; the envelope check does not."""
    e = 0.005 * np.sin(1.5 * T) + 0.004 * np.exp(0.25 * (T - 1.0)) * np.sin(2 * np.pi * 40.0 * T)
    assert np.max(np.abs(e)) < 0.05
    v = judge(run(e), 1)
    assert v.label == "growing-oscillation" and v["growth"].value > 2.0
    # one growing past e_tol fails the tracking criterion first, and the growth criterion beside it
    v4 = judge(run(4 * e), 1)
    assert v4.label == "tracking-lost" and v4.failed == ("tracking", "growth")


def test_torque_criterion_counts_every_step_after_the_settling_time():
    e = 0.01 * np.sin(2.0 * T)
    tau = np.full_like(T, 20.0)
    tau[:5] = 5e4  # the start-up spike is allowed
    assert judge(run(e, tau), 1).stable
    tau[6000] = 1.5e3  # one recorded sample after 1 s above 1e3 N m
    assert judge(run(e, tau), 1).label == "excessive-torque"
    # a spike between recorded samples is seen through the master's every-step window
    calm = np.full_like(T, 20.0)
    assert judge(run(e, calm, window(2e3)), 1).label == "excessive-torque"
    assert judge(run(e, calm, window(2e3)), 1, Thresholds(tau_max=5e3)).stable


def test_a_saturated_loop_is_judged_against_its_limits_not_an_absolute_torque():
    """Behind a 20 N m saturation 1e3 N m never trips; the time at the limit does."""
    e = 0.01 * np.sin(2.0 * T)
    riding = np.where(np.sin(40 * T) > 0, 20.0, -20.0)  # switching between the limits
    v = judge(run(e, riding), 1, limits=(20.0,))
    assert v.label == "saturated" and v["saturation"].value == pytest.approx(1.0)
    assert v["torque"].passed and v["torque"].value == pytest.approx(1.0)
    # the master's every-step count is used when it counted: 1 % of the points is the tolerance
    calm = np.full_like(T, 10.0)
    assert judge(run(e, calm, window(20.0, 90, 20.0)), 1, limits=(20.0,)).stable  # 90 / 9001 < 1 %
    v = judge(run(e, calm, window(20.0, 91, 20.0)), 1, limits=(20.0,))
    assert v.label == "saturated" and v["saturation"].value == pytest.approx(91 / 9001)
    # a torque beyond the actuator's limit is the loop's fault, whatever the tolerance
    assert judge(run(e, calm, window(25.0, 0, 20.0)), 1, limits=(20.0,)).label == "excessive-torque"


def test_the_every_step_window_is_used_when_it_starts_at_the_first_point_after_the_settle_time():
    """A settle time between two communication points: the master starts its window at the next
    point, which still holds every point after the settle time, so its count is the one used."""
    e = 0.01 * np.sin(2.0 * T)
    calm = np.full_like(T, 10.0)  # the recorded rows never touch the limit
    th = Thresholds(t_settle=1.0005)
    v = judge(run(e, calm, window(20.0, 91, 20.0, t_from=1.001)), 1, th, limits=(20.0,))
    assert v.label == "saturated" and v["saturation"].value == pytest.approx(91 / 9001)
    # a window that starts a whole step or more after the settle time misses points: the rows are read
    v = judge(run(e, calm, window(20.0, 91, 20.0, t_from=1.0015)), 1, th, limits=(20.0,))
    assert v.stable and v["saturation"].value == 0.0


def test_a_loop_whose_reference_is_blended_in_is_judged_after_its_blend():
    """``max(t_settle, blend_time)``: an error inside the blend is the blend's, not lost tracking."""
    e = 0.01 * np.sin(2.0 * T) + np.where((T > 1.2) & (T < 1.4), 0.06, 0.0)
    v = judge(run(e), 1)
    assert v.label == "tracking-lost" and v.t_settle == 1.0
    v = judge(run(e), 1, blend_time=1.5)
    assert v.stable and v.t_settle == 1.5 and v.columns()["t_settle"] == 1.5
    assert v["tracking"].value == pytest.approx(np.max(np.abs(e[T >= 1.5 - 1e-12])))
    assert judge(run(e), 1, Thresholds(t_settle=2.0), blend_time=1.5).t_settle == 2.0  # the later one
    assert blend_in_time({"blend_time": 1.5, "L1": 2.0}) == 1.5 and blend_in_time({"L1": 2.0}) == 0.0
    with pytest.raises(SweepError, match="blend_time = -1.0 must be a finite number >= 0"):
        judge(run(e), 1, blend_time=-1.0)


def test_actuator_limits_come_from_the_saturation_switch_and_the_torque_limit():
    on = {"saturation": 1.0, "tau_max[1]": 150.0, "tau_max[2]": 60.0, "tau_limit": 0.0}
    assert actuator_limits(on, 2) == (150.0, 60.0)
    assert actuator_limits({**on, "saturation": 0.0}, 2) is None
    assert actuator_limits({**on, "tau_limit": 100.0}, 2) == (100.0, 60.0)
    assert actuator_limits({"tau_limit": 30.0}, 3) == (30.0, 30.0, 30.0)
    assert actuator_limits({"L2[1]": 60.0}, 1) is None  # the paper's law: no limits


def test_a_diverged_run_is_judged_on_finite_alone():
    div = Divergence(0.5, 500, "plant", "q[1]", math.inf, "non-finite")
    v = judge(run(np.zeros_like(T), divergence=div), 1)
    assert (v.label, v.t_diverged, v.failed) == ("diverged", 0.5, ("finite",))
    assert not any(c.applies for c in v.criteria[1:])


@pytest.mark.parametrize("field, value", [("e_tol", 0.0), ("e_tol", math.nan), ("tau_max", -1.0),
                                          ("tau_max", math.inf), ("t_settle", -0.1), ("growth", 1.0),
                                          ("saturation_tolerance", 1.0), ("saturation_tolerance", -0.01)])
def test_bad_verdict_settings_are_refused(field, value):
    with pytest.raises(SweepError, match=f"verdict setting {field} = "):
        Thresholds(**{field: value})
