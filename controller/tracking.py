"""Backstepping tracking errors and the virtual control, eqs. (5), (6), (8)."""

from __future__ import annotations

import casadi


def backstepping_errors(
    q: casadi.SX, qd: casadi.SX, q_d: casadi.SX, qd_d: casadi.SX, qdd_d: casadi.SX, L1: casadi.SX
) -> tuple[casadi.SX, casadi.SX, casadi.SX, casadi.SX]:
    """Tracking error, virtual control, second error and the virtual control's derivative.

    .. math::

        z_1 = q_d - q \\;(5), \\qquad \\alpha_1 = \\dot q_d + L_1 z_1 \\;(6), \\qquad
        z_2 = \\alpha_1 - \\dot q = \\dot z_1 + L_1 z_1 \\;(8), \\qquad
        \\dot\\alpha_1 = \\ddot q_d + L_1 \\dot z_1, \\; \\dot z_1 = \\dot q_d - \\dot q \\;(6)

    ``alpha1_dot`` uses the measured velocity ``qd`` (not an estimate of
    ``qdd``), so the law needs only ``q`` and ``qd``.  ``L1`` is diagonal,
    given as an ``n x 1`` column and applied elementwise.

    Returns
    -------
    z1, alpha1, z2, alpha1_dot
        ``n x 1`` columns (rad, rad/s, rad/s, rad/s^2).
    """
    z1 = q_d - q
    z1_dot = qd_d - qd
    alpha1 = qd_d + L1 * z1
    z2 = alpha1 - qd
    alpha1_dot = qdd_d + L1 * z1_dot
    return z1, alpha1, z2, alpha1_dot
