"""A manipulator model as CasADi SX expressions, with its parameters as symbols.

Both the derived model (:mod:`plant.lagrangian`) and the paper's printed
matrices (:mod:`plant.printed`) are :class:`SymbolicModel` objects, so the
property checks (:mod:`plant.properties`), the Modelica writer and the FMU
spec treat them alike.  The model is eq. (1) of the paper:

.. math::

    M(q)\\,\\ddot q + C(q, \\dot q)\\,\\dot q + G(q) + F(\\dot q) + \\tau_d(t) = \\tau .
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property

import casadi
import numpy as np

from plant.errors import ConfigurationError, ParameterError


def model_symbols(n: int, names) -> tuple[casadi.SX, casadi.SX, casadi.SX, casadi.SX, casadi.SX]:
    """``q, qd, t, tau, p`` for ``n`` joints, the entries of ``p`` named as ``names`` (``m[1]``, ``g``, ...)
    so that printed expressions read as the parameters they are."""
    q = casadi.SX.sym("q", n)
    qd = casadi.SX.sym("qd", n)
    t = casadi.SX.sym("t")
    tau = casadi.SX.sym("tau", n)
    p = casadi.SX.sym("p", len(names))
    for i, nm in enumerate(names):
        p[i] = casadi.SX.sym(nm)
    return q, qd, t, tau, p


class SymbolicModel:
    """Eq. (1) as SX expressions in ``q, qd, t, tau`` and the parameter vector ``p``.

    Attributes ``M``, ``C``, ``G``, ``F``, ``tau_d``, ``forward_dynamics`` and
    ``energy`` are :class:`casadi.Function` objects with the model's parameter
    values substituted; ``M_p`` etc. keep ``p`` as their last input.

    Parameters
    ----------
    name
        Label used in tables (``"paper arm (tip)"``).
    q, qd, t, tau, p
        The SX symbols (``t`` scalar, ``p`` a column of ``len(p_names)``).
    p_names, p_values
        Structured names and numeric values of ``p``.
    M_expr, C_expr, G_expr, F_expr, tau_d_expr
        ``n x n``, ``n x n``, ``n x 1``, ``n x 1``, ``n x 1`` expressions.
    energy_expr
        Mechanical energy ``T + V`` (J), or ``None`` when the model has none
        (the printed model has no Lagrangian).
    manipulator
        The :class:`plant.arm.Manipulator` the model was derived from (its
        parameter declarations), or ``None`` for the printed model.
    """

    def __init__(
        self,
        name: str,
        q: casadi.SX,
        qd: casadi.SX,
        t: casadi.SX,
        tau: casadi.SX,
        p: casadi.SX,
        p_names: Sequence[str],
        p_values: Sequence[float],
        M_expr: casadi.SX,
        C_expr: casadi.SX,
        G_expr: casadi.SX,
        F_expr: casadi.SX,
        tau_d_expr: casadi.SX,
        energy_expr: casadi.SX | None = None,
        manipulator: object | None = None,
    ) -> None:
        n = q.numel()
        self.name = name
        self.n = n
        self.q, self.qd, self.t, self.tau, self.p = q, qd, t, tau, p
        self.p_names = tuple(p_names)
        self.p_values = np.asarray(p_values, dtype=float).ravel()
        if len(self.p_names) != p.numel() or self.p_values.size != p.numel():
            raise ConfigurationError(
                f"{name}: {p.numel()} parameter symbols, {len(self.p_names)} names, "
                f"{self.p_values.size} values"
            )
        if not np.all(np.isfinite(self.p_values)):
            bad = [nm for nm, v in zip(self.p_names, self.p_values) if not np.isfinite(v)]
            raise ParameterError(f"{name}: parameters {bad} are not finite")
        self.M_expr, self.C_expr, self.G_expr = M_expr, C_expr, G_expr
        self.F_expr, self.tau_d_expr, self.energy_expr = F_expr, tau_d_expr, energy_expr
        self.manipulator = manipulator

    # ------------------------------------------------------------------ expressions
    @cached_property
    def qdd_expr(self) -> casadi.SX:
        """Forward dynamics ``qdd = M^{-1} (tau - C qd - G - F - tau_d)`` by a linear solve.

        ``casadi.solve`` on SX factorises ``M`` symbolically (QR); no inverse is formed.
        """
        rhs = self.tau - casadi.mtimes(self.C_expr, self.qd) - self.G_expr - self.F_expr - self.tau_d_expr
        return casadi.solve(self.M_expr, rhs)

    @cached_property
    def M_dot_expr(self) -> casadi.SX:
        """``M' = sum_i (dM/dq_i) qd_i``, formed symbolically (Property 2, eq. (3))."""
        n = self.n
        dM = casadi.jacobian(casadi.vec(self.M_expr), self.q)  # (n*n) x n
        return casadi.reshape(casadi.mtimes(dM, self.qd), n, n)

    def _sub(self, expr: casadi.SX) -> casadi.SX:
        return casadi.substitute(expr, self.p, casadi.DM(self.p_values))

    # ------------------------------------------------------------------ functions with p fixed
    @cached_property
    def M(self) -> casadi.Function:
        """``M(q)``: the n x n inertia matrix."""
        return casadi.Function("M", [self.q], [self._sub(self.M_expr)], ["q"], ["M"])

    @cached_property
    def C(self) -> casadi.Function:
        """``C(q, qd)``: the Coriolis/centripetal matrix (``C qd`` is the force)."""
        return casadi.Function("C", [self.q, self.qd], [self._sub(self.C_expr)], ["q", "qd"], ["C"])

    @cached_property
    def G(self) -> casadi.Function:
        """``G(q)``: the gravity torques."""
        return casadi.Function("G", [self.q], [self._sub(self.G_expr)], ["q"], ["G"])

    @cached_property
    def F(self) -> casadi.Function:
        """``F(qd) = F_c sign(qd) + F_v qd``: the friction torques."""
        return casadi.Function("F", [self.qd], [self._sub(self.F_expr)], ["qd"], ["F"])

    @cached_property
    def tau_d(self) -> casadi.Function:
        """``tau_d(t) = d_amp sin(d_omega t)``: the disturbance torques."""
        return casadi.Function("tau_d", [self.t], [self._sub(self.tau_d_expr)], ["t"], ["tau_d"])

    @cached_property
    def forward_dynamics(self) -> casadi.Function:
        """``qdd(t, q, qd, tau)`` from eq. (1) by a linear solve."""
        return casadi.Function(
            "forward_dynamics",
            [self.t, self.q, self.qd, self.tau],
            [self._sub(self.qdd_expr)],
            ["t", "q", "qd", "tau"],
            ["qdd"],
        )

    @cached_property
    def energy(self) -> casadi.Function:
        """Mechanical energy ``T + V`` (J) as a function of ``(q, qd)``."""
        if self.energy_expr is None:
            raise ConfigurationError(f"{self.name} has no Lagrangian, so no energy function")
        return casadi.Function("energy", [self.q, self.qd], [self._sub(self.energy_expr)], ["q", "qd"], ["energy"])

    # ------------------------------------------------------------------ functions of p
    @cached_property
    def M_p(self) -> casadi.Function:
        """``M(q, p)`` with the parameters as an input."""
        return casadi.Function("M_p", [self.q, self.p], [self.M_expr], ["q", "p"], ["M"])

    @cached_property
    def C_p(self) -> casadi.Function:
        """``C(q, qd, p)``."""
        return casadi.Function("C_p", [self.q, self.qd, self.p], [self.C_expr], ["q", "qd", "p"], ["C"])

    @cached_property
    def G_p(self) -> casadi.Function:
        """``G(q, p)``."""
        return casadi.Function("G_p", [self.q, self.p], [self.G_expr], ["q", "p"], ["G"])

    @cached_property
    def forward_dynamics_p(self) -> casadi.Function:
        """``qdd(t, q, qd, tau, p)``."""
        return casadi.Function(
            "forward_dynamics_p",
            [self.t, self.q, self.qd, self.tau, self.p],
            [self.qdd_expr],
            ["t", "q", "qd", "tau", "p"],
            ["qdd"],
        )

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r}, n={self.n}>"
