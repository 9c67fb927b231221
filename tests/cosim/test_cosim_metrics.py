"""Metrics against closed-form values of analytic signals."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.experiments.metrics import format_table, joint_metrics
from cosim.results.result import Divergence, SimulationResult


def result(diverged: bool = False) -> SimulationResult:
    t = np.linspace(0.0, 4.0, 400_001)  # four periods of 1 s
    q_d = np.zeros_like(t)
    q = -0.3 * np.sin(2 * np.pi * t) * (t >= 1.0) - 0.5 * (t < 1.0)  # e = 0.5 before 1 s, 0.3 sin after
    tau = 2.0 * np.cos(2 * np.pi * t) + 1.0
    div = Divergence(4.0, 400_001, "plant", "q[1]", float("inf"), "non-finite") if diverged else None
    return SimulationResult(t, {"controller.q_d[1]": q_d, "plant.q[1]": q, "controller.tau[1]": tau}, divergence=div)


def test_metrics_equal_their_closed_forms():
    m = joint_metrics(result(), "x", 1, transient=1.0)
    assert m.rms_error_after == pytest.approx(0.3 / np.sqrt(2), rel=1e-4)
    assert m.rms_error == pytest.approx(np.sqrt((0.25 * 1 + 0.045 * 3) / 4), rel=1e-4)
    assert m.max_error_after == pytest.approx(0.3, rel=1e-6)
    assert m.peak_torque == pytest.approx(3.0)
    assert m.effort == pytest.approx(np.sqrt(2.0**2 / 2 + 1.0), rel=1e-4)  # RMS of 2 cos + 1
    assert m.chattering == pytest.approx((4 * 2.0) * 4 / 4.0, rel=1e-4)  # TV of 2 cos: 4 A = 8 per period, 4 periods in 4 s


def test_table_flags_a_diverged_run():
    text = format_table([joint_metrics(result(diverged=True), "ARNN", 1, transient=1.0)])
    assert "ARNN (DIVERGED at t=4 s)" in text and "RMS e [rad]" in text
