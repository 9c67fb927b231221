"""Sampled-rate techniques of the ARNN law: command filter, smooth projection, saturation.

Each is switched by a parameter of :mod:`controller.parameters` (``command_filter``,
``projection``, ``saturation``) whose off-value 0 gives the paper's law bit for bit:
the switch selects with ``if_else`` between the paper's expression and the modified
one, so with the switch off the generated code returns the paper's value itself.
The boundary layer of the robust term is in :mod:`controller.robust`.  What each
changes in the paper's stability argument (section 3, eqs. (39)-(46)) is said
where it is implemented.
"""

from __future__ import annotations

import casadi


def command_filter_rhs(alpha1_c: casadi.SX, alpha1_c_dot: casadi.SX, chi1: casadi.SX,
                       alpha1: casadi.SX, L1: casadi.SX, omega: casadi.SX, zeta: casadi.SX
                       ) -> tuple[casadi.SX, casadi.SX, casadi.SX]:
    """Derivatives of the command filter's states and of the filter-error compensation.

    Command-filtered backstepping (J. A. Farrell, M. Polycarpou, M. Sharma, W. Dong,
    "Command filtered backstepping", IEEE TAC 54(6):1391-1395, 2009):
    the virtual control ``alpha1`` (6) is passed through a second-order filter whose
    states are the filtered command ``alpha1_c`` and its derivative ``alpha1_c'``,

    .. math::

        \\dot\\alpha_{1c} &= \\alpha'_{1c} \\\\
        \\dot\\alpha'_{1c} &= -2 \\zeta_f \\omega_f \\alpha'_{1c}
                            - \\omega_f^2 (\\alpha_{1c} - \\alpha_1) \\\\
        \\dot\\chi_1 &= -L_1 \\chi_1 - (\\alpha_{1c} - \\alpha_1)

    (per joint; transfer function ``omega_f^2 / (s^2 + 2 zeta_f omega_f s + omega_f^2)``
    from ``alpha1`` to ``alpha1_c``).  The law then uses ``alpha1_c'`` where the paper
    uses the analytic ``alpha1' = q_d'' + L1 (q_d' - qd)``, ``alpha1_c`` for
    ``alpha1``, the error ``z2_c = alpha1_c - qd`` for ``z2`` and the compensated
    tracking error ``v1 = z1 - chi1`` for the coupling term ``z1`` of (33).

    Stability argument.  With ``z1' = -L1 z1 - (alpha1_c - alpha1) + z2_c`` the
    compensation gives ``v1' = -L1 v1 + z2_c`` exactly, so the paper's Lyapunov
    function (39)-(40) written in ``(v1, z2_c)`` instead of ``(z1, z2)``,
    ``V = v1^T v1 / 2 + z2_c^T M z2_c / 2 + sum tr(W~^T W~) / (2 k)``, has the same
    derivative bound (41)-(46): the paper's result holds for ``(v1, z2_c)``
    (Farrell et al., their stability theorem).  The tracking error is ``z1 = v1 + chi1``; ``chi1``
    is the filter error ``alpha1_c - alpha1`` through the stable first-order
    ``1/(s + L1)``, and the filter error is of order ``|alpha1''| / omega_f^2`` (it
    vanishes as ``omega_f`` grows; Farrell et al.).  The analytic
    ``alpha1'`` is no longer needed, so ``qd`` no longer reaches ``tau`` through
    ``L1 Mhat``: it only enters through ``L2 z2_c`` and ``Chat``.

    Parameters
    ----------
    alpha1_c, alpha1_c_dot, chi1
        The filter states and the compensation state (``n x 1``).
    alpha1
        The virtual control (6) at the held sample.
    L1, omega, zeta
        The backstepping gain (``n x 1``), ``omega_f > 0`` and ``zeta_f > 0``.

    Returns
    -------
    d_alpha1_c, d_alpha1_c_dot, d_chi1
    """
    err = alpha1_c - alpha1
    return (alpha1_c_dot,
            -2.0 * zeta * omega * alpha1_c_dot - omega * omega * err,
            -L1 * chi1 - err)


def smooth_projection(W: casadi.SX, update: casadi.SX, W_max: casadi.SX, epsilon: casadi.SX,
                      enabled: casadi.SX | bool = True) -> casadi.SX:
    """The smooth projection operator ``Proj(W, update)`` onto the ball ``||W|| <= W_max``.

    E. Lavretsky, K. A. Wise, *Robust and Adaptive Control*, Springer 2013,
    chapter 11 (the projection operator); the operator of Pomet & Praly (IEEE TAC
    37(6), 1992), a smooth form of the parameter projection of Ioannou & Sun,
    *Robust Adaptive Control* (Prentice Hall 1996).  With the convex function

    .. math::

        f(W) = \\frac{(1 + \\epsilon) \\|W\\|^2 - W_{max}^2}{\\epsilon W_{max}^2},
        \\qquad \\nabla f = \\frac{2 (1 + \\epsilon)}{\\epsilon W_{max}^2} W

    the projected update is

    .. math::

        \\operatorname{Proj}(W, y) = \\begin{cases}
            y - f(W) \\dfrac{W W^T}{\\|W\\|^2} y & f(W) > 0 \\text{ and } W^T y > 0 \\\\
            y & \\text{otherwise}
        \\end{cases}

    so it is ``y`` itself inside ``||W|| <= W_max / sqrt(1 + epsilon)``, the outward
    radial part is removed progressively across the band, and entirely at
    ``||W|| = W_max``: the ball ``f <= 1`` is invariant and the map is Lipschitz in
    ``W`` (so RK4 integrates it without a switching surface).

    Sampled use: ``f`` is taken as ``min(f, 1)``, which changes nothing in
    continuous time (the trajectory never leaves ``f <= 1``) but keeps the
    held-input RK4 stable when one step carries ``W`` past the boundary: beyond it
    the outward part stays fully removed instead of being reversed with a gain
    that grows like ``(f - 1) / (epsilon W_max)``, which made the projected ODE
    stiff (RK4 diverged for updates of order ``epsilon W_max / dt``).  A step may
    then end outside the ball by at most the tangential motion of that step (second
    order in ``dt``), and the next steps do not push it further out.

    Stability argument.  ``W~^T (Proj(W, y) - y) <= 0`` whenever the ideal weights
    lie in the ball (Lavretsky & Wise, chapter 11), so the projection only adds a
    non-positive term to the derivative of the paper's ``V`` (40): every bound of
    (41)-(46) still holds, and the weights are bounded, ``||W|| <= W_max``, for
    every ``z2``, without relying on the e-modification (which the paper needs to
    bound the weights, (42)-(43)).  The cost: ``W_max`` must be at least the norm
    of the ideal weights (a bound on ``M, C, G, F`` over the workspace), or the
    network cannot reach them.  Bounded weights also bound ``Mhat`` and so the
    loop gain of the ``Mhat alpha1'`` term.

    Parameters
    ----------
    W, update
        One weight vector (``m x 1``) and its unprojected derivative.
    W_max, epsilon
        Bound (> 0) and band width (in (0, 1]).
    enabled
        Condition under which the projection acts (the ``projection`` switch);
        otherwise ``update`` itself is returned.  Folded into the one selection
        so that the generated code selects once per weight vector.
    """
    norm2 = casadi.sumsqr(W)
    f = ((1.0 + epsilon) * norm2 - W_max * W_max) / (epsilon * W_max * W_max)
    radial = casadi.dot(W, update)
    safe = casadi.if_else(norm2 > 0, norm2, 1.0)
    projected = update - casadi.fmin(f, 1.0) * radial / safe * W
    acts = casadi.logic_and(f > 0, radial > 0)
    if enabled is not True:
        acts = casadi.logic_and(enabled, acts)
    return casadi.if_else(acts, projected, update)


def saturate(tau: casadi.SX, tau_max: casadi.SX) -> casadi.SX:
    """Per-joint actuator saturation ``sat(tau_i) = min(max(tau_i, -tau_max_i), tau_max_i)``.

    Stability argument.  With the applied torque ``sat(tau)`` instead of ``tau`` the
    derivative of the paper's ``V`` gains ``z2^T (sat(tau) - tau)``, which is not
    sign-definite: the paper's global (semi-global) result becomes a regional one,
    valid where the unsaturated law stays within the limits, and in general only a
    region of attraction can be claimed (see e.g. Karason & Annaswamy, "Adaptive
    control in the presence of input constraints", IEEE TAC 39(11), 1994; Tarbouriech
    et al., *Stability and Stabilization of Linear Systems with Saturating Actuators*,
    Springer 2011).  In the ARNN the adaptation is stopped on saturated joints
    (:func:`unsaturated`), so the network does not learn from the part of the error
    the actuator could not act on.
    """
    return casadi.fmin(casadi.fmax(tau, -tau_max), tau_max)


def unsaturated(tau: casadi.SX, tau_max: casadi.SX) -> casadi.SX:
    """1 on the joints whose command is within ``[-tau_max_i, tau_max_i]``, else 0.

    The ARNN multiplies the gradient terms of row ``k`` of the adaptation laws (38)
    (the terms in ``z2_k``) by this indicator when the saturation is on: learning
    stops on a saturated joint, and the e-modification leakage alone acts there.
    That is conditional updating, the simplest anti-windup of an adaptation law
    (K. J. Astrom, B. Wittenmark, *Adaptive Control*, 2nd ed., 1995, chapter 11,
    "practical issues": stop the parameter update while the actuator saturates;
    the modified-error method of Karason & Annaswamy 1994 is the refined form).
    Lyapunov: on a saturated joint the gradient's cancellation of the term
    ``z2_k W~_k^T Xi`` is lost, which is the ``z2^T (sat(tau) - tau)`` defect of
    :func:`saturate`; the leakage keeps the weights bounded meanwhile.
    """
    return casadi.if_else(casadi.fabs(tau) <= tau_max, 1.0, 0.0)
