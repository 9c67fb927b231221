"""The model-based backstepping baseline, law (18), built from the plant's own functions.

.. math::

    \\tau = M(q) \\dot\\alpha_1 + C(q, \\dot q) \\alpha_1 + G(q) + F(\\dot q)
           + L_2 z_2 + z_1 + \\tau_{SMC} \\qquad (17), (18)

with ``z1, z2, alpha1, alpha1_dot`` of eqs. (5)-(8) and ``tau_SMC`` the
robust term (37) (defaults: the ARNN's ``eta_P``, ``xi = 0``; set
``eta_P = 0`` for the pure model-based law).  ``M, C, G, F`` are the true
model: the ``casadi.Function`` objects of a :class:`plant.SymbolicModel`
(default :func:`plant.paper_arm`), called on SX symbols so the law and the
plant share one derivation.  The disturbance ``tau_d`` is unknown to the
controller.  It has no state.  In its servo variant (``BacksteppingServoController``), with ``saturation`` on, ``tau`` is clipped per joint
to ``[-tau_max_i, tau_max_i]`` (:func:`controller.techniques.saturate`) before the
optional ``tau_limit``.
"""

from __future__ import annotations

import casadi

from controller import parameters
from controller.robust import limit_torque, robust_term
from controller.techniques import saturate
from controller.symbolic import (
    Q_D, TAU, TAU_SMC, Z1, Z2, ControllerFunctions, Signal, build_functions,
)
from controller.tracking import backstepping_errors
from controller.trajectory import desired_trajectory

MODEL_IDENTIFIER = "BacksteppingController"
#: The same law with the saturation compiled in.
SERVO_IDENTIFIER = "BacksteppingServoController"

SIGNALS: tuple[Signal, ...] = (
    TAU, Q_D, Z1, Z2,
    Signal("y_hat", "joint", "N.m",
           "Model term y = M alpha1' + C alpha1 + G + F, eq. (17), from the true model."),
    TAU_SMC,
)


def backstepping_functions(arm=None, servo: bool = False) -> ControllerFunctions:
    """Law (18) as CasADi functions, for ``arm`` (default ``plant.paper_arm()``).

    Parameters
    ----------
    arm
        Any object with ``casadi.Function`` attributes ``M(q)``, ``C(q, qd)``,
        ``G(q)``, ``F(qd)`` of the same ``n`` (a :class:`plant.SymbolicModel`), or a
        :class:`plant.SerialChain` / :class:`plant.Manipulator`, derived here.

    For a spatial chain ``M`` comes from the composite rigid bodies and ``C`` from the
    Christoffel symbols of that ``M`` (:mod:`plant.spatial`), so ``C alpha1`` is the factor of
    Property 2, the one the stability argument of law (18) uses; its code is generated whole
    (for the Panda about 6,300 operations, evaluated once per communication step: the law has
    no state, so the FMU computes its output once per input).
    """
    import plant  # the plant package builds its model only when asked

    if arm is None:
        arm = plant.paper_arm()
    elif isinstance(arm, (plant.SerialChain, plant.Manipulator)):
        arm = plant.derive_model(arm)
    n = arm.M.size1_in(0)
    parameters.check_dimensions(n, 1)

    ident = SERVO_IDENTIFIER if servo else MODEL_IDENTIFIER

    def law(t, x, u, p, n_, m_):
        P = parameters.split(ident, p, n, 1)
        q, qd = u[:n], u[n:]
        q_d, qd_d, qdd_d = desired_trajectory(
            t, P["traj_offset"], P["traj_amplitude"], P["traj_omega"], P["traj_phase"]
        )
        z1, alpha1, z2, alpha1_dot = backstepping_errors(q, qd, q_d, qd_d, qdd_d, P["L1"])
        y = (casadi.mtimes(arm.M(q), alpha1_dot) + casadi.mtimes(arm.C(q, qd), alpha1)
             + arm.G(q) + arm.F(qd))
        tau_smc = robust_term(z2, P["eta_P"], P["xi"], P["boundary_layer"])
        tau_law = y + P["L2"] * z2 + z1 + tau_smc
        if servo:
            tau_law = casadi.if_else(P["saturation"] > 0, saturate(tau_law, P["tau_max"]), tau_law)
        tau = limit_torque(tau_law, P["tau_limit"])
        return casadi.SX(0, 1), {"tau": tau, "q_d": q_d, "z1": z1, "z2": z2, "y_hat": y,
                                 "tau_smc": tau_smc}

    return build_functions(ident, law, SIGNALS, (), parameters.size(ident, n, 1), n, 1)
