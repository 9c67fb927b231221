"""The desired trajectory: paper defaults and analytic derivatives against finite differences."""

from __future__ import annotations

import casadi
import numpy as np
import pytest

from controller.parameters import ParameterSet
from controller.trajectory import desired_trajectory


def _trajectory_function(n):
    t = casadi.SX.sym("t")
    o, a, w, ph = (casadi.SX.sym(s, n) for s in ("o", "a", "w", "ph"))
    return casadi.Function("traj", [t, o, a, w, ph], list(desired_trajectory(t, o, a, w, ph)))


def test_defaults_are_the_papers_trajectory():
    ps = ParameterSet.default("ARNNController")
    f = _trajectory_function(3)
    for t in (0.0, 0.37, 2.5, 7.1):
        q_d = f(t, ps["traj_offset"], ps["traj_amplitude"], ps["traj_omega"], ps["traj_phase"])[0]
        expected = [np.sin(1.5 * t), 0.5 * np.sin(2 * t), np.sin(1.5 * t)]
        np.testing.assert_allclose(q_d.full().ravel(), expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("n", [1, 3, 6])
def test_derivatives_match_central_differences(rng, n):
    f = _trajectory_function(n)
    o, a = rng.uniform(-1, 1, n), rng.uniform(-2, 2, n)
    w, ph = rng.uniform(0.1, 3, n), rng.uniform(-np.pi, np.pi, n)
    h = 1e-5
    for t in rng.uniform(0, 10, 5):
        q, qd, qdd = (v.full().ravel() for v in f(t, o, a, w, ph))
        qp, qdp, _ = (v.full().ravel() for v in f(t + h, o, a, w, ph))
        qm, qdm, _ = (v.full().ravel() for v in f(t - h, o, a, w, ph))
        # central difference error ~ h^2 |q'''| / 6 <= 1e-10 * 27 * 2 / 6
        np.testing.assert_allclose(qd, (qp - qm) / (2 * h), rtol=0, atol=1e-8)
        np.testing.assert_allclose(qdd, (qdp - qdm) / (2 * h), rtol=0, atol=1e-8)
