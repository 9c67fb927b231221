"""Symbolic derivation of the planar n-link manipulator from its Lagrangian, in CasADi SX.

Everything is symbolic, the parameters included, so one derivation per ``n``
serves every parameter set and the FMU can expose the parameters.

Kinematics (angles from the downward vertical, each joint relative to the
previous link; ``x`` horizontal, ``y`` up):

.. math::

    \\theta_k = \\sum_{j \\le k} q_j, \\qquad
    u(\\theta) = (\\sin\\theta, -\\cos\\theta), \\qquad
    o_1 = 0,\\; o_{k+1} = o_k + l_k\\, u(\\theta_k), \\qquad
    c_k = o_k + r_{c,k}\\, u(\\theta_k).

Lagrangian ``L = T - V`` with

.. math::

    T = \\sum_k \\tfrac12 m_k \\lVert \\dot c_k \\rVert^2 + \\tfrac12 I_{c,k} \\dot\\theta_k^2
        + \\tfrac12 m_p \\lVert \\dot o_{n+1} \\rVert^2
      = \\tfrac12 \\dot q^T M(q) \\dot q, \\qquad
    V = \\sum_k m_k\\, g\\, y(c_k) + m_p\\, g\\, y(o_{n+1}),

(``m_p`` the payload, a point mass at the tip ``o_{n+1}`` of the last link), gives eq. (1) of
the paper with

.. math::

    M = \\frac{\\partial^2 T}{\\partial \\dot q^2}, \\quad
    C_{kj} = \\sum_i \\Gamma_{ijk} \\dot q_i, \\quad
    \\Gamma_{ijk} = \\tfrac12 \\Big(\\frac{\\partial M_{kj}}{\\partial q_i}
        + \\frac{\\partial M_{ki}}{\\partial q_j} - \\frac{\\partial M_{ij}}{\\partial q_k}\\Big), \\quad
    G = \\frac{\\partial V}{\\partial q},

    F(\\dot q) = F_c \\operatorname{sign}(\\dot q) + F_v \\dot q, \\qquad
    \\tau_d(t) = d_{amp} \\sin(d_\\omega t).

With C from the Christoffel symbols of a symmetric M, ``M' - 2C`` is skew-symmetric
(Property 2, eq. (3)); :mod:`plant.properties` proves it for each model.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi

from plant.arm import Manipulator, parameter_names, parameter_slices
from plant.chain import SerialChain
from plant.errors import ConfigurationError
from plant.symbolic_model import SymbolicModel, model_symbols


@dataclass(frozen=True)
class LagrangianExpressions:
    """The symbols and expressions of one derivation (see the module docstring)."""

    n: int
    q: casadi.SX
    qd: casadi.SX
    t: casadi.SX
    tau: casadi.SX
    p: casadi.SX
    M: casadi.SX
    C: casadi.SX
    G: casadi.SX
    F: casadi.SX
    tau_d: casadi.SX
    kinetic: casadi.SX
    potential: casadi.SX


def _check_n(n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, int):
        raise ConfigurationError(f"n must be an integer >= 1, not {n!r}")
    if n < 1:
        raise ConfigurationError(f"n = {n}: a manipulator needs n >= 1 links")
    return n


def christoffel_C(M: casadi.SX, q: casadi.SX, qd: casadi.SX) -> casadi.SX:
    """The Coriolis matrix from the Christoffel symbols of the first kind of ``M(q)``.

    .. math::

        C_{kj} = \\sum_i \\tfrac12 \\Big(\\frac{\\partial M_{kj}}{\\partial q_i}
                 + \\frac{\\partial M_{ki}}{\\partial q_j}
                 - \\frac{\\partial M_{ij}}{\\partial q_k}\\Big) \\dot q_i
    """
    n = q.numel()
    dM = [casadi.jacobian(M[:, j], q) for j in range(n)]  # dM[j][k, i] = dM_kj / dq_i
    C = casadi.SX.zeros(n, n)
    for k in range(n):
        for j in range(n):
            acc = 0
            for i in range(n):
                acc += 0.5 * (dM[j][k, i] + dM[i][k, j] - dM[j][i, k]) * qd[i]
            C[k, j] = acc
    return C


@lru_cache(maxsize=16)
def lagrangian_expressions(n: int) -> LagrangianExpressions:
    """Derive ``M, C, G, F, tau_d, T, V`` for ``n`` links with symbolic parameters ``p``.

    ``p`` is ordered as :func:`plant.arm.parameter_names`.  The result is cached
    per ``n`` (the expressions are immutable).
    """
    n = _check_n(n)
    q, qd, t, tau, p = model_symbols(n, parameter_names(n))
    sl = parameter_slices(n)
    m, l, r_c, I_c = p[sl["m"]], p[sl["l"]], p[sl["r_c"]], p[sl["I_c"]]
    g = p[sl["g"]]
    F_c, F_v, d_amp, d_omega = p[sl["F_c"]], p[sl["F_v"]], p[sl["d_amp"]], p[sl["d_omega"]]

    kinetic = casadi.SX(0)
    potential = casadi.SX(0)
    o = casadi.SX.zeros(2)
    theta = casadi.SX(0)
    theta_dot = casadi.SX(0)
    for k in range(n):
        theta = theta + q[k]
        theta_dot = theta_dot + qd[k]
        u = casadi.vertcat(casadi.sin(theta), -casadi.cos(theta))
        c = o + r_c[k] * u
        c_dot = casadi.mtimes(casadi.jacobian(c, q), qd)
        kinetic += 0.5 * m[k] * casadi.dot(c_dot, c_dot) + 0.5 * I_c[k] * theta_dot**2
        potential += m[k] * g * c[1]
        o = o + l[k] * u
    payload = p[sl["payload"]]
    tip_dot = casadi.mtimes(casadi.jacobian(o, q), qd)
    kinetic += 0.5 * payload * casadi.dot(tip_dot, tip_dot)
    potential += payload * g * o[1]

    M = casadi.hessian(kinetic, qd)[0]
    if casadi.depends_on(M, qd):  # T is quadratic in qd, so this cannot happen
        raise AssertionError("derived M depends on qd")
    G = casadi.gradient(potential, q)
    C = christoffel_C(M, q, qd)
    F = F_c * casadi.sign(qd) + F_v * qd
    tau_d = d_amp * casadi.sin(d_omega * t)
    return LagrangianExpressions(n, q, qd, t, tau, p, M, C, G, F, tau_d, kinetic, potential)


def derive_model(arm: Manipulator | SerialChain, name: str | None = None) -> SymbolicModel:
    """The derived model of ``arm``: eq. (1) with M, C, G from the Lagrangian (planar arm) or from
    the rigid-body algorithms (spatial chain, :func:`plant.spatial.derive_spatial`).

    Parameters
    ----------
    arm
        The manipulator data: a planar :class:`plant.Manipulator` or a :class:`plant.SerialChain`
        (:func:`plant.robot`, :func:`plant.from_urdf`); its parameter values fill ``p``.
    name
        Label for tables; defaults to ``arm.name``.
    """
    if isinstance(arm, SerialChain):
        from plant.spatial import derive_spatial

        return derive_spatial(arm, name)
    if not isinstance(arm, Manipulator):
        raise ConfigurationError(f"derive_model needs a plant.Manipulator or a plant.SerialChain, not {arm!r}")
    e = lagrangian_expressions(arm.n)
    return SymbolicModel(
        name=name or arm.name,
        q=e.q, qd=e.qd, t=e.t, tau=e.tau, p=e.p,
        p_names=parameter_names(arm.n),
        p_values=arm.parameter_vector(),
        M_expr=e.M, C_expr=e.C, G_expr=e.G, F_expr=e.F, tau_d_expr=e.tau_d,
        energy_expr=e.kinetic + e.potential,
        manipulator=arm,
    )
