"""Metrics against closed-form values of analytic signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.experiments.metrics import chattering, convergence_time, format_table, joint_metrics
from cosim.results.result import Divergence, SimulationResult


def result(diverged: bool = False, window: dict | None = None) -> SimulationResult:
    t = np.linspace(0.0, 4.0, 400_001)  # four periods of 1 s
    q_d = np.zeros_like(t)
    q = -0.3 * np.sin(2 * np.pi * t) * (t >= 1.0) - 0.5 * (t < 1.0)  # e = 0.5 before 1 s, 0.3 sin after
    tau = 2.0 * np.cos(2 * np.pi * t) + 1.0
    div = Divergence(4.0, 400_001, "plant", "q[1]", float("inf"), "non-finite") if diverged else None
    meta = {"h": 1e-5, **({"window": window} if window else {})}
    return SimulationResult(t, {"controller.q_d[1]": q_d, "plant.q[1]": q, "controller.tau[1]": tau},
                            divergence=div, metadata=meta)


def test_metrics_equal_their_closed_forms():
    m = joint_metrics(result(), "x", 1, transient=1.0)
    assert m.rms_error_after == pytest.approx(0.3 / np.sqrt(2), rel=1e-4)
    assert m.rms_error == pytest.approx(np.sqrt((0.25 * 1 + 0.045 * 3) / 4), rel=1e-4)
    assert m.max_error_after == pytest.approx(0.3, rel=1e-6)
    assert m.peak_torque == pytest.approx(3.0)
    assert m.rms_torque_after == pytest.approx(np.sqrt(2.0**2 / 2 + 1.0), rel=1e-4)  # RMS of 2 cos + 1
    # TV of 2 cos: 4 A = 8 per period, 3 periods in the 3 s after the transient
    assert m.chattering_after == pytest.approx(8.0, rel=1e-4)
    assert m.sampled == "recorded"


def test_torque_metrics_come_from_every_step_when_the_master_summarised_them():
    window = {"t_from": 1.0, "n_samples": 300_001,
              "signals": {"plant.tau[1]": {"total_variation": 90.0, "rms": 1.5, "max_abs": 7.0, "max_abs_run": 5e4}}}
    m = joint_metrics(result(window=window), "x", 1, transient=1.0)
    assert m.sampled == "every step"
    assert (m.peak_torque, m.peak_torque_after, m.rms_torque_after) == (5e4, 7.0, 1.5)
    assert m.chattering_after == pytest.approx(90.0 / 3.0)


@pytest.mark.parametrize("amplitude, frequency", [(0.5, 50.0), (2.0, 1.0), (10.0, 500.0)])
def test_chattering_of_a_square_wave_is_4_A_f(amplitude, frequency):
    """A square wave of amplitude A and frequency f jumps by 2A twice per period: TV/s = 4 A f.
    Sampled 100 times per period (as a zero-order hold holds it) over 7 whole periods and the
    first sample of the next."""
    periods = 7
    k = np.arange(periods * 100 + 1)
    tau = amplitude * np.where((k // 50) % 2 == 0, 1.0, -1.0)
    assert chattering(tau, periods / frequency) == pytest.approx(4 * amplitude * frequency, rel=1e-12)


def test_convergence_time_of_a_known_exponential():
    """e = e0 exp(-t/T) enters the band |e| <= b at t = T ln(e0/b), and stays."""
    e0, T, band = 0.1, 0.0125, 0.001
    t = np.arange(0, 1.0, 1e-5)
    expected = T * math.log(e0 / band)
    assert convergence_time(t, e0 * np.exp(-t / T), band) == pytest.approx(expected, abs=1e-5)
    # an error that leaves the band again late converges only after that
    e = e0 * np.exp(-t / T)
    e[(t > 0.5) & (t < 0.6)] = 2 * band
    assert convergence_time(t, e, band) == pytest.approx(0.6, abs=1e-5)
    # never inside at the end: undefined
    assert math.isnan(convergence_time(t, np.full_like(t, 2 * band), band))


def test_table_flags_a_diverged_run():
    text = format_table([joint_metrics(result(diverged=True), "ARNN", 1, transient=1.0)])
    assert "ARNN (DIVERGED at t=4 s)" in text and "RMS e [rad]" in text
