"""The PD baseline: the ARNN's law (33) without the network and the robust term.

.. math::

    \\tau = L_2 z_2 + z_1 = L_2 (\\dot z_1 + L_1 z_1) + z_1

i.e. a PD law on the tracking error with ``K_P = L2 L1 + 1`` and ``K_D = L2``
(per joint), and no model, feedforward or adaptation.  It has no state.
Its servo variant (``PDServoController``, ``servo=True``) has the saturation compiled in: with
``saturation`` on, ``tau`` is clipped per joint to ``[-tau_max_i, tau_max_i]``
(:func:`controller.techniques.saturate`) before the optional ``tau_limit``.
"""

from __future__ import annotations

import casadi

from controller import parameters
from controller.robust import limit_torque
from controller.techniques import saturate
from controller.symbolic import Q_D, TAU, Z1, Z2, ControllerFunctions, Signal, build_functions
from controller.tracking import backstepping_errors
from controller.trajectory import reference

MODEL_IDENTIFIER = "PDController"
SERVO_IDENTIFIER = "PDServoController"

SIGNALS: tuple[Signal, ...] = (TAU, Q_D, Z1, Z2)


def law(t, x, u, p, n: int, m: int, servo: bool = False, trajectory: str = "paper"):
    """``tau = L2 z2 + z1`` on SX symbols (``servo``: the saturation compiled in; ``trajectory``:
    :func:`controller.trajectory.reference`)."""
    P = parameters.split(SERVO_IDENTIFIER if servo else MODEL_IDENTIFIER, p, n, m)
    q, qd = u[:n], u[n:2 * n]
    q_d, qd_d, qdd_d = reference(t, u, P, n, trajectory)
    z1, _, z2, _ = backstepping_errors(q, qd, q_d, qd_d, qdd_d, P["L1"])
    tau_law = P["L2"] * z2 + z1
    if servo:
        tau_law = casadi.if_else(P["saturation"] > 0, saturate(tau_law, P["tau_max"]), tau_law)
    tau = limit_torque(tau_law, P["tau_limit"])
    return casadi.SX(0, 1), {"tau": tau, "q_d": q_d, "z1": z1, "z2": z2}


def pd_functions(n: int = 3, servo: bool = False, trajectory: str = "paper") -> ControllerFunctions:
    """The PD baseline as CasADi functions for ``n`` joints (no states); ``servo``: ``PDServoController``;
    ``trajectory``: ``"paper"`` or ``"inputs"`` (:mod:`controller.trajectory`)."""
    parameters.check_dimensions(n, 1)
    ident = SERVO_IDENTIFIER if servo else MODEL_IDENTIFIER
    return build_functions(ident, lambda t, x, u, p, n_, m_: law(t, x, u, p, n_, m_, servo, trajectory),
                           SIGNALS, (), parameters.size(ident, n, 1), n, 1, trajectory=trajectory)
