"""The forward dynamics of the planar chain in absolute angles: what the plant FMU evaluates.

The derived model (:mod:`plant.lagrangian`) gives eq. (1) of the paper through ``M``, ``C``
(Christoffel symbols) and ``G`` as CasADi expands them: sums over the links of products of the
sines and cosines of the absolute angles, about 590 operations per evaluation for three links
after common subexpressions are shared.  The same Lagrangian written in the absolute angles
``theta_a = q_1 + ... + q_a`` has a closed form with one parameter-only coefficient per pair of
links, which costs about a sixth of that (and its coefficients are computed once per parameter
set, not at every evaluation):

.. math::

    T = \\tfrac12 \\sum_{a,b} K_{ab} \\cos(\\theta_a - \\theta_b)\\,\\omega_a \\omega_b, \\qquad
    V = -g \\sum_a \\kappa_a \\cos\\theta_a, \\qquad \\omega = \\dot\\theta,

    K_{aa} = I_{c,a} + m_a r_{c,a}^2 + l_a^2 \\mu_a, \\quad
    K_{ab} = l_a\\,(m_b r_{c,b} + l_b \\mu_b) \\;(a < b), \\quad
    \\kappa_a = m_a r_{c,a} + l_a \\mu_a, \\quad
    \\mu_a = \\sum_{k > a} m_k + m_p

(``mu_a`` is the mass carried beyond link ``a``, the payload ``m_p`` at the tip included; the
kinematics are those of :mod:`plant.lagrangian`: angles from the downward vertical).  Lagrange's
equations in ``theta`` are

.. math::

    \\sum_b K_{ab} \\big(\\cos(\\theta_a - \\theta_b)\\,\\ddot\\theta_b
        + \\sin(\\theta_a - \\theta_b)\\,\\omega_b^2\\big) + g\\,\\kappa_a \\sin\\theta_a = Q_a,
    \\qquad Q_a = \\tau'_a - \\tau'_{a+1}, \\quad \\tau' = \\tau - F(\\dot q) - \\tau_d(t)

(``Q`` the generalised forces of the joint torques ``tau'``, ``tau'_{n+1} = 0``), so with
``H_ab = K_ab cos(theta_a - theta_b)``, symmetric positive definite,

.. math::

    H(\\theta)\\,\\ddot\\theta = Q - b(\\theta, \\omega), \\qquad
    \\ddot q_1 = \\ddot\\theta_1, \\quad \\ddot q_a = \\ddot\\theta_a - \\ddot\\theta_{a-1}.

It is eq. (1) with ``M = L^T H L``, ``C qd + G = L^T b`` (``L`` the lower triangle of ones,
``theta = L q``); :func:`joint_space_terms` returns those for the tests, which check them and
``qdd`` against the Christoffel form for several ``n`` and random arms.  The cosines and sines of
the differences come from those of the angles (``cos(a - b) = cos a cos b + sin a sin b``), so
one evaluation takes ``n`` sine-cosine pairs; ``H theta_dd = Q - b`` is solved by an ``L D L^T``
factorisation (``n`` divisions, no square root).  The values agree with the Christoffel form
to round-off, not bit for bit: the operations differ.
"""

from __future__ import annotations

import casadi
import numpy as np

from plant.arm import parameter_slices
from plant.errors import ConfigurationError
from plant.symbolic_model import SymbolicModel


def _coefficients(model: SymbolicModel) -> tuple[list[list[casadi.SX]], list[casadi.SX]]:
    """``K`` (n x n, symmetric) and ``g kappa`` (n) as expressions of the parameters ``p``."""
    n, p = model.n, model.p
    sl = parameter_slices(n)
    m, l, r_c, I_c = p[sl["m"]], p[sl["l"]], p[sl["r_c"]], p[sl["I_c"]]
    g, payload = p[sl["g"]], p[sl["payload"]]
    mu = [None] * n  # mass beyond link a
    beyond = payload
    for a in reversed(range(n)):
        mu[a] = beyond
        beyond = beyond + m[a]
    kappa = [m[a] * r_c[a] + l[a] * mu[a] for a in range(n)]
    K = [[None] * n for _ in range(n)]
    for a in range(n):
        K[a][a] = I_c[a] + m[a] * r_c[a] ** 2 + l[a] ** 2 * mu[a]
        for b in range(a + 1, n):
            K[a][b] = K[b][a] = l[a] * kappa[b]
    return K, [g * kappa[a] for a in range(n)]


def _absolute_terms(model: SymbolicModel) -> tuple[list[list[casadi.SX]], list[casadi.SX]]:
    """``H(theta)`` (n x n) and ``b(theta, omega)`` (n) of the module docstring."""
    n, q, qd = model.n, model.q, model.qd
    K, g_kappa = _coefficients(model)
    theta, omega = [], []
    th, om = casadi.SX(0), casadi.SX(0)
    for a in range(n):
        th = q[a] if a == 0 else th + q[a]
        om = qd[a] if a == 0 else om + qd[a]
        theta.append(th)
        omega.append(om)
    s = [casadi.sin(th) for th in theta]
    c = [casadi.cos(th) for th in theta]
    w2 = [om * om for om in omega]
    H = [[None] * n for _ in range(n)]
    S = [[None] * n for _ in range(n)]  # K_ab sin(theta_a - theta_b), antisymmetric
    for a in range(n):
        H[a][a] = K[a][a]
        for b in range(a + 1, n):
            cos_ab = c[a] * c[b] + s[a] * s[b]
            sin_ab = s[a] * c[b] - c[a] * s[b]
            H[a][b] = H[b][a] = K[a][b] * cos_ab
            S[a][b] = K[a][b] * sin_ab
            S[b][a] = -S[a][b]
    b_vec = []
    for a in range(n):
        acc = g_kappa[a] * s[a]
        for b in range(n):
            if b != a:
                acc = acc + S[a][b] * w2[b]
        b_vec.append(acc)
    return H, b_vec


def ldl_solve(A: list[list[casadi.SX]], rhs: list[casadi.SX]) -> list[casadi.SX]:
    """Solve ``A x = rhs`` for a symmetric positive definite ``A`` by ``A = L D L^T``.

    ``L`` unit lower triangular, ``D`` diagonal; ``n`` divisions (``1 / D_jj``), no square root.
    Only the lower triangle of ``A`` is read.
    """
    n = len(rhs)
    L = [[None] * n for _ in range(n)]
    LD = [[None] * n for _ in range(n)]  # L_ij D_jj
    D_inv = [None] * n
    for j in range(n):
        d = A[j][j]
        for k in range(j):
            d = d - L[j][k] * LD[j][k]
        D_inv[j] = 1.0 / d
        for i in range(j + 1, n):
            acc = A[i][j]
            for k in range(j):
                acc = acc - L[i][k] * LD[j][k]
            LD[i][j] = acc
            L[i][j] = acc * D_inv[j]
    y = []
    for i in range(n):
        acc = rhs[i]
        for k in range(i):
            acc = acc - L[i][k] * y[k]
        y.append(acc)
    x = [None] * n
    for i in reversed(range(n)):
        acc = y[i] * D_inv[i]
        for k in range(i + 1, n):
            acc = acc - L[k][i] * x[k]
        x[i] = acc
    return x


def _check(model: SymbolicModel) -> None:
    if not isinstance(model, SymbolicModel) or model.manipulator is None:
        raise ConfigurationError(
            f"the absolute-angle form needs a model derived from a plant.Manipulator, not {model!r}"
        )


def forward_dynamics_expr(model: SymbolicModel) -> casadi.SX:
    """``qdd(t, q, qd, tau, p)`` of eq. (1) in the absolute-angle form (module docstring).

    Parameters
    ----------
    model
        A model derived from a :class:`plant.Manipulator` (:func:`plant.derive_model`); its
        symbols ``t, q, qd, tau, p`` are the expression's, and its ``F`` and ``tau_d``
        expressions give ``tau' = tau - F - tau_d``.

    Returns
    -------
    casadi.SX
        ``n x 1``, equal to :attr:`~plant.symbolic_model.SymbolicModel.qdd_expr` to round-off.
    """
    _check(model)
    n = model.n
    H, b = _absolute_terms(model)
    tau_j = model.tau - model.F_expr - model.tau_d_expr
    Q = [tau_j[a] - tau_j[a + 1] if a + 1 < n else tau_j[a] for a in range(n)]
    theta_dd = ldl_solve(H, [Q[a] - b[a] for a in range(n)])
    return casadi.vertcat(*[theta_dd[0]] + [theta_dd[a] - theta_dd[a - 1] for a in range(1, n)])


def joint_space_terms(model: SymbolicModel) -> tuple[casadi.SX, casadi.SX]:
    """``(M, C qd + G)`` rebuilt from the absolute-angle form: ``L^T H L`` and ``L^T b``.

    For the tests: both equal the Lagrangian's ``M`` and ``C qd + G`` (:mod:`plant.lagrangian`).
    """
    _check(model)
    n = model.n
    H, b = _absolute_terms(model)
    L = casadi.SX(np.tril(np.ones((n, n))))  # theta = L q
    H_sx = casadi.blockcat(H)
    return casadi.mtimes([L.T, H_sx, L]), casadi.mtimes(L.T, casadi.vertcat(*b))
