"""The laws on the true plant, sampled: what the README reports about step sizes.

Plant: ``plant.paper_arm().forward_dynamics`` by one RK4 step per sample with
the torque held; controller: output at the sample, weights by one RK4 step
with ``(q, qd)`` held (the FMU rule).  Paper gains and defaults, q(0) =
(0.1, 0, -0.1), qd(0) = 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from controller.arnn import arnn_functions
from controller.parameters import ParameterSet
from controller.pd import pd_functions


@pytest.fixture(scope="module")
def forward_dynamics():
    import plant

    return plant.paper_arm().forward_dynamics


def _closed_loop(fun, p, fd, h, t_stop):
    """Return (times, z1 history, last outputs dict); stops early when the loop blows up."""
    ode = fun.ode.expand() if fun.ode.size1_in(1) else None
    x = np.array(fun.initial_state(p)).ravel()
    s = np.array([0.1, 0.0, -0.1, 0.0, 0.0, 0.0])
    sl = fun.output_slices()
    z1s, sig = [], {}

    def f(t, state, tau):
        return np.r_[state[3:], np.array(fd(t, state[:3], state[3:], tau)).ravel()]

    for k in range(int(round(t_stop / h))):
        t = k * h
        u = s.copy()
        y = np.array(fun.output(t, x, u, p)).ravel()
        sig = {name: y[piece] for name, piece in sl.items()}
        if not (np.all(np.isfinite(y)) and np.max(np.abs(y)) < 1e6):
            break
        z1s.append(sig["z1"])
        tau = sig["tau"]
        k1 = f(t, s, tau)
        k2 = f(t + h / 2, s + h / 2 * k1, tau)
        k3 = f(t + h / 2, s + h / 2 * k2, tau)
        k4 = f(t + h, s + h * k3, tau)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if ode is not None:
            def g(tt, xx):
                return np.array(ode(tt, xx, u, p)).ravel()
            a1 = g(t, x)
            a2 = g(t + h / 2, x + h / 2 * a1)
            a3 = g(t + h / 2, x + h / 2 * a2)
            a4 = g(t + h, x + h * a3)
            x = x + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return np.array(z1s), sig


@pytest.mark.slow
def test_arnn_tracks_with_a_small_sample_period(forward_dynamics):
    fun = arnn_functions(3)
    z1, sig = _closed_loop(fun, ParameterSet.default("ARNNController").vector(), forward_dynamics,
                           h=2e-5, t_stop=0.05)
    assert len(z1) == 2500, "the loop blew up at h = 2e-5 s"
    assert np.max(np.abs(z1[-500:])) < 0.25 * np.max(np.abs(z1[:10])), "z1 did not shrink"
    assert sig["W_norm_M"] > 0 and sig["W_norm_G"] > 0


def test_arnn_diverges_at_a_tenth_of_a_millisecond(forward_dynamics):
    """The paper's gains: the M-network loop is unstable when sampled at 1e-4 s (README, "The controllers")."""
    fun = arnn_functions(3)
    z1, _ = _closed_loop(fun, ParameterSet.default("ARNNController").vector(), forward_dynamics,
                         h=1e-4, t_stop=0.01)
    assert len(z1) < 20, f"expected the sampled loop to blow up within 20 steps, ran {len(z1)}"


def test_pd_tracks_at_a_tenth_of_a_millisecond(forward_dynamics):
    fun = pd_functions(3)
    z1, _ = _closed_loop(fun, ParameterSet.default("PDController", 3, 1).vector(), forward_dynamics,
                         h=1e-4, t_stop=0.3)
    assert len(z1) == 3000
    assert np.max(np.abs(z1[-1000:])) < 0.05   # gravity over K_P = L2 L1 + 1 leaves about 0.02 rad
