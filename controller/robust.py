"""The robust (sliding-mode) term (37), its optional boundary layer, and the torque limit."""

from __future__ import annotations

import casadi


def unit_vector(z2: casadi.SX, boundary_layer: casadi.SX) -> casadi.SX:
    """``z2 / ||z2||`` (0 at ``z2 = 0``), or ``z2 / max(||z2||, phi)`` with a boundary layer ``phi > 0``.

    The denominator is never 0, so no branch of the generated code divides by zero.
    """
    norm = casadi.norm_2(z2)
    denominator = casadi.if_else(norm > 0, casadi.fmax(norm, boundary_layer), 1.0)
    return z2 / denominator


def sign_term(z2: casadi.SX, boundary_layer: casadi.SX) -> casadi.SX:
    """Elementwise ``sgn(z2)`` (0 at 0), or ``sat(z2 / phi)`` with a boundary layer ``phi > 0``."""
    phi = casadi.if_else(boundary_layer > 0, boundary_layer, 1.0)
    sat = casadi.fmin(casadi.fmax(z2 / phi, -1.0), 1.0)
    return casadi.if_else(boundary_layer > 0, sat, casadi.sign(z2))


def robust_term(
    z2: casadi.SX, eta_P: casadi.SX, xi: casadi.SX, boundary_layer: casadi.SX
) -> casadi.SX:
    """The robust term of the ARNN law, eq. (37).

    .. math::

        \\tau_{SMC} = \\xi \\frac{z_2}{\\|z_2\\|} + \\eta_P \\operatorname{sgn}(z_2)

    taken as 0 where ``z2 = 0``.  ``eta_P`` is diagonal (an ``n x 1``
    column).  With ``boundary_layer = phi > 0`` the discontinuities are
    replaced by ``z2 / max(||z2||, phi)`` and ``sat(z2 / phi)``, which equal
    the paper's terms outside the layer ``||z2|| >= phi`` (resp. ``|z2_i| >= phi``).

    Stability argument with ``phi > 0``: outside the layer the robust term is the
    paper's, so the derivative of the Lyapunov function (40) obeys the paper's bound
    there; inside, the term is a finite gain ``(xi + eta_P) / phi`` on ``z2`` and
    only the bound on the network error is lost.  The result is uniform ultimate
    boundedness: ``z2`` enters and stays in a residual set of size of order
    ``phi`` (J.-J. E. Slotine, W. Li, *Applied Nonlinear Control*, Prentice Hall
    1991, chapter 7, the continuous approximation of switching control laws;
    H. K. Khalil, *Nonlinear Systems*, 3rd ed., 2002, section 14.1), instead of
    the paper's asymptotic convergence.  At a sampling period ``h`` the
    discontinuous ``sgn(z2)`` chatters with an amplitude of order ``eta_P h / M``
    in ``qd``; the layer removes that chattering when ``phi`` exceeds it.
    """
    return xi * unit_vector(z2, boundary_layer) + eta_P * sign_term(z2, boundary_layer)


def limit_torque(tau: casadi.SX, tau_limit: casadi.SX) -> casadi.SX:
    """Clip each joint torque to ``[-tau_limit, tau_limit]``; ``tau_limit = 0`` means no limit."""
    clipped = casadi.fmin(casadi.fmax(tau, -tau_limit), tau_limit)
    return casadi.if_else(tau_limit > 0, clipped, tau)
