"""Shared helpers of the controller tests: random samples and the reference in dict form."""

from __future__ import annotations

import numpy as np

from controller.parameters import ParameterSet


def as_dict(ps: ParameterSet) -> dict[str, np.ndarray]:
    """Parameter name -> numpy array, the form the numpy references take."""
    return {name: ps[name] for name, _ in ps.values}


def random_inputs(rng: np.random.Generator, n: int) -> tuple[float, np.ndarray, np.ndarray]:
    """A time in [0, 10] s and (q, qd) over and beyond the paper's operating region."""
    return float(rng.uniform(0, 10)), rng.uniform(-1.5, 1.5, n), rng.uniform(-2.0, 2.0, n)


def assert_close(actual, expected, rtol=1e-12, what=""):
    """Relative agreement with an absolute floor of rtol (entries near 0)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = np.maximum(np.abs(expected), 1.0)
    err = np.max(np.abs(actual - expected) / scale) if actual.size else 0.0
    assert err <= rtol, f"{what}: max relative difference {err:.3g} > {rtol:g}"


def arnn_state(weights, ps: ParameterSet) -> np.ndarray:
    """The ARNN state from its weights: the command filter's states at their start values.

    ``alpha1_c(0) = q_d'(0)``, ``alpha1_c'(0) = q_d''(0)``, ``chi1(0) = 0``, from the
    reference's parameters (written here, not taken from the law).
    """
    a, w, phi = ps["traj_amplitude"], ps["traj_omega"], ps["traj_phase"]
    return np.concatenate([np.asarray(weights, float), a * w * np.cos(phi), -a * w * w * np.sin(phi),
                           np.zeros(ps.n)])


def evaluate(fun, t, x, q, qd, ps: ParameterSet) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(xdot, outputs by signal)`` of a law's CasADi functions (``fun.ode``, ``fun.output``) at
    ``t, x`` with the inputs ``u = (q, qd)`` and the parameter set ``ps``."""
    u = np.concatenate([q, qd])
    y = fun.output(t, x, u, ps.vector()).full().ravel()
    xdot = fun.ode(t, x, u, ps.vector()).full().ravel()
    return xdot, {s: y[sl] for s, sl in fun.output_slices().items()}
