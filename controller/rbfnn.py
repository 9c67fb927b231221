"""The RBFNN baseline (the paper's reference [3]) in the Lewis filtered-error form.

[3] (Pham & Wang 2015) publishes neither code nor numbers.  Its controller is
the well-known adaptive RBF-network controller with a robust compensator,
one network approximating the whole nonlinear term.  Written with the
ARNN's names:

.. math::

    r &= \\dot z_1 + \\Lambda z_1 \\;(= z_2), \\qquad
    s = (z_1, \\dot z_1, q_d, \\dot q_d, \\ddot q_d) \\in \\mathbb{R}^{5n} \\\\
    \\tau &= W \\Xi(s) + K_v r + v, \\qquad v = \\eta_P \\operatorname{sgn}(r) \\\\
    \\dot W &= k_W r \\Xi(s)^T - \\eta_W k_W \\|r\\| W

with ``Lambda = L1``, ``K_v = L2``, ``W`` an ``n x m`` matrix (state
``W[k,l]``, index ``(k-1) m + (l-1)``), weights starting at 0, ``Xi`` the
same Gaussian basis as the ARNN's (eq. (22)) with its own width default.  The
weight law is Lewis's ``W' = F Xi r^T - kappa F ||r|| W`` with ``F = k_W``,
``kappa = eta_W``, the same e-modification as the ARNN's (38).  Unlike the
ARNN's (33) there is no ``z1`` term: the Lewis form closes the loop on ``r``
alone.
"""

from __future__ import annotations

import casadi

from controller import parameters
from controller.rbf import gaussian_basis
from controller.robust import limit_torque, sign_term
from controller.symbolic import Q_D, TAU, Z1, ControllerFunctions, Signal, build_functions
from controller.trajectory import desired_trajectory

MODEL_IDENTIFIER = "RBFNNController"

SIGNALS: tuple[Signal, ...] = (
    TAU, Q_D, Z1,
    Signal("z2", "joint", "rad/s", "Filtered tracking error r = z1' + L1 z1 (equals the ARNN's z2)."),
    Signal("y_hat", "joint", "N.m", "Network output W Xi(s), the approximation of the nonlinear term."),
    Signal("tau_smc", "joint", "N.m", "Robust compensator v = eta_P sgn(r)."),
    Signal("W_norm", "scalar", "", "Frobenius norm of the weights W."),
)


def state_names(n: int, m: int = 5) -> tuple[str, ...]:
    """``W[k,l]``: weight of node ``l`` in the output of joint ``k``, ``l`` fastest."""
    return tuple(f"W[{k},{l}]" for k in range(1, n + 1) for l in range(1, m + 1))


def law(t, x, u, p, n: int, m: int):
    """The Lewis-form RBFNN law on SX symbols (see the module docstring)."""
    P = parameters.split(MODEL_IDENTIFIER, p, n, m)
    q, qd = u[:n], u[n:]
    q_d, qd_d, qdd_d = desired_trajectory(
        t, P["traj_offset"], P["traj_amplitude"], P["traj_omega"], P["traj_phase"]
    )
    z1 = q_d - q
    z1_dot = qd_d - qd
    r = z1_dot + P["L1"] * z1
    Xi = gaussian_basis(casadi.vertcat(z1, z1_dot, q_d, qd_d, qdd_d), P["rbf_centre"], P["rbf_width"])
    W = [x[k * m:(k + 1) * m] for k in range(n)]
    f_hat = casadi.vertcat(*[casadi.dot(W[k], Xi) for k in range(n)])
    v = P["eta_P"] * sign_term(r, P["boundary_layer"])
    tau = limit_torque(f_hat + P["L2"] * r + v, P["tau_limit"])
    r_norm = casadi.norm_2(r)
    xdot = casadi.vertcat(*[P["k_W"] * Xi * r[k] - P["eta_W"] * P["k_W"] * r_norm * W[k]
                            for k in range(n)])
    signals = {"tau": tau, "q_d": q_d, "z1": z1, "z2": r, "y_hat": f_hat, "tau_smc": v,
               "W_norm": casadi.norm_2(x)}
    return xdot, signals


def rbfnn_functions(n: int = 3, m: int = 5) -> ControllerFunctions:
    """The RBFNN baseline as CasADi functions for ``n`` joints and ``m`` nodes."""
    parameters.check_dimensions(n, m)
    return build_functions(MODEL_IDENTIFIER, law, SIGNALS, state_names(n, m),
                           parameters.size(MODEL_IDENTIFIER, n, m), n, m)
