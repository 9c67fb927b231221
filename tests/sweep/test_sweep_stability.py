"""The linearised sampled-loop analysis and the bracket logic (cosim.studies.stability), against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.studies.stability import (
    Bracket, gauss_seidel_limit, gains, initial_bracket, limit_at_pose, predicted_limit, sampled_loop_matrix,
    spectral_radius,
)
from cosim.studies.plan import SweepError


def _scalar(a, Kp, Kd):
    return np.array([[a]]), np.array([[Kp]]), np.array([[Kd]])


def test_loop_matrix_is_the_exact_zoh_discretisation():
    # a double integrator q'' = a u, u held: q1 = q0 + h qd0 + h^2/2 a u, qd1 = qd0 + h a u, u = -Kp q0 - Kd qd0
    a, Kp, Kd, h = 2.0, 51.0, 10.0, 0.03
    A = sampled_loop_matrix(*_scalar(a, Kp, Kd), h, "gauss-seidel")
    x0 = np.array([0.3, -0.7])
    u = -Kp * x0[0] - Kd * x0[1]
    expected = np.array([x0[0] + h * x0[1] + 0.5 * h * h * a * u, x0[1] + h * a * u])
    assert A @ x0 == pytest.approx(expected, rel=1e-14)
    # Jacobi: the torque of the previous sample
    J = sampled_loop_matrix(*_scalar(a, Kp, Kd), h, "jacobi")
    xm1 = np.array([0.1, 0.2])
    u = -Kp * xm1[0] - Kd * xm1[1]
    nxt = J @ np.concatenate([x0, xm1])
    assert nxt[:2] == pytest.approx([x0[0] + h * x0[1] + 0.5 * h * h * a * u, x0[1] + h * a * u], rel=1e-14)
    assert nxt[2:] == pytest.approx(x0)


@pytest.mark.parametrize("a,L1,L2", [(1.0, 5.0, 10.0), (1.0, 80.0, 60.0), (27.6, 80.0, 60.0), (3.0, 1.0, 0.5)])
def test_closed_form_equals_the_eigenvalue_crossing(a, L1, L2):
    Kp, Kd = L1 * L2 + 1.0, L2
    h_cf = gauss_seidel_limit(a * Kp, a * Kd)
    h_num = limit_at_pose(*_scalar(a, Kp, Kd), "gauss-seidel")
    assert h_num == pytest.approx(h_cf, rel=1e-8)
    rho = lambda h: float(spectral_radius(sampled_loop_matrix(*_scalar(a, Kp, Kd), h, "gauss-seidel")))
    assert rho(h_cf * (1 - 1e-4)) < 1.0 < rho(h_cf * (1 + 1e-4))


def test_closed_form_values_by_hand():
    # PD, a = 1/M = 1, L1 = 5, L2 = 10: the z = -1 bound 2/(a L2) = 0.2 is below 2 L2/(L1 L2 + 1) = 20/51
    assert gauss_seidel_limit(51.0, 10.0) == pytest.approx(0.2, rel=1e-15)
    # L1 = 80, L2 = 60: the |z| = 1 bound 2 L2/(L1 L2 + 1) = 120/4801 is the smaller one
    assert gauss_seidel_limit(4801.0, 60.0) == pytest.approx(120.0 / 4801.0, rel=1e-15)


def test_backstepping_gains_include_the_model_velocity_feedback():
    M = np.array([[2.0, 0.3], [0.3, 1.0]])
    Kp, Kd = gains("BacksteppingController", [80.0, 80.0], [60.0, 60.0], M)
    assert Kp == pytest.approx(4801.0 * np.eye(2))
    assert Kd == pytest.approx(60.0 * np.eye(2) + 80.0 * M)
    with pytest.raises(SweepError, match="ARNNController"):
        gains("ARNNController", [1.0], [1.0], M)


@pytest.mark.parametrize("controller", ["PDController", "BacksteppingController"])
def test_prediction_picks_the_hardest_pose_and_matches_its_closed_form(controller):
    # M(q) = diag(1 + 0.5 cos q1, 2): lambda_max(M^-1) = 1/(1 + 0.5 cos q1), largest at q1 = pi
    M_of_q = lambda q: np.diag([1.0 + 0.5 * math.cos(q[0]), 2.0])
    qs = np.column_stack([np.linspace(0, math.pi, 7), np.zeros(7)])
    pred = predicted_limit(controller, "gauss-seidel", M_of_q, qs, [80.0, 80.0], [60.0, 60.0])
    assert pred.lambda_max_Minv == pytest.approx(2.0)
    assert pred.q_worst[0] == pytest.approx(math.pi)
    extra = 80.0 if controller == "BacksteppingController" else 0.0
    assert pred.closed_form == pytest.approx(gauss_seidel_limit(2.0 * 4801.0, 2.0 * 60.0 + extra), rel=1e-15)
    assert pred.h_limit == pytest.approx(pred.closed_form, rel=1e-8)
    jac = predicted_limit(controller, "jacobi", M_of_q, qs, [80.0, 80.0], [60.0, 60.0])
    assert jac.closed_form is None and jac.h_limit < pred.h_limit  # the extra delay costs stability


def test_bracket_from_grid_reports_nonmonotone_regions():
    b = initial_bracket([1e-3, 2e-3, 4e-3, 8e-3], [True, True, False, True])
    assert (b.h_lo, b.h_hi, b.nonmonotone) == (2e-3, 4e-3, [8e-3])
    assert initial_bracket([1e-3, 2e-3], [True, True]).h_hi is None
    none = initial_bracket([1e-3, 2e-3], [False, False])
    assert none.h_lo is None and none.h_hi == 1e-3 and none.done(0.01)


def test_bisection_converges_to_a_known_threshold():
    h_star = 0.0123456
    b = Bracket(0.01, 0.02)
    while not b.done(1e-3):
        h = b.next_step()
        b.update(h, h < h_star)
    assert b.h_lo <= h_star <= b.h_hi and b.width() <= 1e-3
    assert b.rounds == math.ceil(math.log2(math.log(2.0) / math.log(1.001)))
