"""The linearised communication step of the monolithic reference (the prediction's Jacobian), against
central differences of the step itself, and the trajectory it is taken along."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master.reference import SampledReference
from tests.cosim.toy_loop import CONNECTIONS, toy_controller, toy_plant


@pytest.fixture(scope="module")
def reference():
    return SampledReference({"plant": toy_plant(), "controller": toy_controller()}, CONNECTIONS, jit=False)


def _step(ref, h, scheme, X, t):
    step, _ = ref._step_function(h, scheme, ())
    return np.asarray(step(X, t)[0]).ravel()


@pytest.mark.parametrize("scheme", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("h, n_internal", [(1e-3, (1, 1)), (2.5e-3, (3, 3)), (0.04, (40, 40))])
def test_tangent_is_the_step_jacobian(reference, scheme, h, n_internal, rng):
    """J V from CasADi's forward mode equals central differences of the step (their error is
    O(eps^2 |F'''|) + O(1e-16 / eps) of the states' scale: 1e-7 at eps = 1e-5), with the columns'
    norms as logged; 40 internal steps use the rolled-up internal loop."""
    n = len(reference.state_layout())
    loop = reference.tangent_function(scheme, n_internal, 2, 3)
    X = rng.normal(size=(n, 3))
    V = np.linalg.qr(rng.normal(size=(n, 2)))[0]
    t = np.array([[0.1, 0.1 + h, 0.1 + 2 * h]])
    Vn, logs = loop(V, X, t, np.full((1, 3), h))
    Vn, logs = np.asarray(Vn), np.asarray(logs)
    eps = 1e-5
    W = V
    for k in range(3):
        JW = np.column_stack([(_step(reference, h, scheme, X[:, k] + eps * W[:, j], t[0, k])
                               - _step(reference, h, scheme, X[:, k] - eps * W[:, j], t[0, k])) / (2 * eps)
                              for j in range(2)])
        norms = np.linalg.norm(JW, axis=0)
        np.testing.assert_allclose(logs[:, k], np.log(norms), rtol=0, atol=1e-6)
        W = JW / norms
        np.testing.assert_allclose(Vn[:, 2 * k:2 * k + 2], W, rtol=0, atol=1e-6)


def test_trajectory_holds_the_states_and_the_inputs_of_the_run(reference):
    h = 1e-3
    times, S, div = reference.trajectory(h, 0.2, every=10)
    assert div is None and np.allclose(times, np.arange(0, 21) * 10 * h)
    layout = reference.state_layout()
    res = reference.run(h=h, t_stop=0.2, record=["plant.x[1]", "controller.tau[1]"], record_every=10)
    np.testing.assert_array_equal(S[layout.index("plant.x[1]")], res["plant.x[1]"])
    np.testing.assert_array_equal(S[layout.index("plant.tau[1]")], res["controller.tau[1]"])  # what the plant got
