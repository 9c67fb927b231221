"""The stability verdict of one run: a growing oscillation or a large torque is never 'stable'."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.results.result import Divergence, SimulationResult
from cosim.studies.plan import Recording, SweepError
from cosim.studies.stability import classify

T = np.arange(0.0, 10.0 + 1e-9, 1e-3)
Q_D = np.sin(1.5 * T)


def run(e: np.ndarray, tau: np.ndarray | None = None, window: dict | None = None, divergence=None):
    tau = np.full_like(T, 20.0) if tau is None else tau
    signals = {"controller.q_d[1]": Q_D, "plant.q[1]": Q_D - e, "controller.tau[1]": tau}
    return SimulationResult(T, signals, divergence=divergence, metadata={"window": window} if window else {})


def test_a_steady_tracking_error_is_stable():
    e = 0.01 * np.sin(2.0 * T) + 0.004 * np.sin(T)  # varies with the trajectory and the disturbance
    assert classify(run(e), 1, Recording()) == ("stable", None)


def test_a_slowly_growing_oscillation_is_not_stable():
    """Amplitude 0.004 rad growing at 0.25 /s (a 9.5x growth over 9 s): still inside e_tol = 0.05 rad at
    the end, so the tolerance alone would call it stable; the envelope check does not."""
    e = 0.005 * np.sin(1.5 * T) + 0.004 * np.exp(0.25 * (T - 1.0)) * np.sin(2 * np.pi * 40.0 * T)
    assert np.max(np.abs(e[T >= 7.5])) < 0.05
    assert classify(run(e), 1, Recording()) == ("growing-oscillation", None)
    # one growing past e_tol is a bounded (here: not yet diverged) oscillation
    assert classify(run(4 * e), 1, Recording())[0] == "bounded-oscillation"


def test_torque_criterion_counts_every_step_after_the_settling_time():
    e = 0.01 * np.sin(2.0 * T)
    tau = np.full_like(T, 20.0)
    tau[:5] = 5e4  # the start-up spike is allowed
    assert classify(run(e, tau), 1, Recording())[0] == "stable"
    tau[6000] = 1.5e3  # one recorded sample after 1 s above 1e3 N m
    assert classify(run(e, tau), 1, Recording())[0] == "excessive-torque"
    # a spike between recorded samples is seen through the master's every-step window
    calm = np.full_like(T, 20.0)
    window = {"t_from": 1.0, "n_samples": 900_001,
              "signals": {"plant.tau[1]": {"max_abs": 2e3, "rms": 20.0, "total_variation": 1.0, "max_abs_run": 5e4}}}
    assert classify(run(e, calm, window), 1, Recording())[0] == "excessive-torque"
    assert classify(run(e, calm, window), 1, Recording(tau_max=5e3))[0] == "stable"


def test_a_diverged_run_is_diverged():
    div = Divergence(0.5, 500, "plant", "q[1]", math.inf, "non-finite")
    assert classify(run(np.zeros_like(T), divergence=div), 1, Recording()) == ("diverged", 0.5)


@pytest.mark.parametrize("field, value", [("e_tol", 0.0), ("e_tol", math.nan), ("tau_max", -1.0),
                                          ("tau_max", math.inf), ("t_settle", -0.1), ("growth", 1.0),
                                          ("sample", 0.0), ("bound", math.nan)])
def test_bad_verdict_settings_are_refused(field, value):
    with pytest.raises(SweepError, match=f"recording setting {field} = "):
        Recording(**{field: value})
