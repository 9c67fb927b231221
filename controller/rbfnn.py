"""The RBFNN baseline (the paper's reference [3]) in the Lewis filtered-error form.

[3] (Pham & Wang 2015) publishes neither code nor numbers.  Its controller is
the well-known adaptive RBF-network controller with a robust compensator,
one network approximating the whole nonlinear term.  Written with the
ARNN's names:

.. math::

    r &= \\dot z_1 + \\Lambda z_1 \\;(= z_2), \\qquad
    s_i = \\frac{q_i - o_{s,i}}{\\rho_{s,i}}, \\; i = 1..n \\\\
    \\tau &= W \\Xi(s) + K_v r + z_1 + v, \\qquad
    v = \\xi \\frac{r}{\\|r\\|} + \\eta_P \\operatorname{sgn}(r) \\\\
    \\dot W &= k_W r \\Xi(s)^T - \\eta_W k_W \\|r\\| W

with ``Lambda = L1``, ``K_v = L2``, ``o_s = rbf_q_offset``,
``rho_s = rbf_q_range``, ``W`` an ``n x N`` matrix (state ``W[k,l]``, index
``(k-1) N + (l-1)``), weights starting at 0, and ``Xi`` a Gaussian basis with
one node at every point of the lattice ``{c_1..c_m}^n`` (``c = rbf_centre``,
``N = m^n`` nodes, :func:`controller.rbf.lattice_gaussian_basis`).  The weight
law is Lewis's ``W' = F Xi r^T - kappa F ||r|| W`` with ``F = k_W``,
``kappa = eta_W``.

What the network must learn.  With ``tau`` above, the plant
``M qdd + C qd + G + F + tau_d = tau`` gives

.. math::

    M \\dot r = -(C + K_v) r - z_1 - v + (W \\Xi(s) - f), \\qquad
    f = M (\\ddot q_d + \\Lambda \\dot z_1) + C (\\dot q_d + \\Lambda z_1) + G + F + \\tau_d

so the network's target is ``f``, about ``M qdd_d + C qd + G + F`` once the
errors are small: on the paper's arm and trajectory 30-45 N m on joint 1,
almost all of it the gravity ``G_1(q)``.

Choice of the input ``s``.  ``f`` depends on ``q``, ``qd`` and ``qdd_d``.  On a
sinusoidal reference ``qdd_d = -omega^2 (q_d - o)``, and after the transient
``q ~ q_d``, so ``M(q) qdd_d`` and ``G(q)`` (the dominant part) are functions of
``q`` alone; the velocity terms ``C qd`` and ``F(qd) = F_c sgn(qd)`` (a few
N m, and the Coulomb part is discontinuous, which no Gaussian network
represents) are left, with ``tau_d``, to ``K_v r + v``.  A lattice over ``q``
needs ``m^n`` nodes (125 for the paper's ``n = 3, m = 5``); one over
``(q, qd)`` would need ``m^(2n)`` (15625), and the old input
``(z1, z1', q_d, qd_d, qdd_d)`` with centres on the diagonal of a 15-D space
could represent nothing (its output stayed near 1 % of the torque).  The
lattice over positions is also what makes the learning *repeat*: the
paper's ``q_d = (sin 1.5t, 0.5 sin 2t, sin 1.5t)`` passes every node's
neighbourhood several times in 10 s (its full state ``(q, qd)`` only repeats
after 4 pi s), so the regressor is persistently exciting on the nodes near
the orbit.  Scaling each ``q_i`` by the reference's offset and amplitude puts
the orbit in the box ``[-1, 1]^n`` that the default levels
``(-1, -0.5, 0, 0.5, 1)`` cover.

Learning rate and leakage.  With ``r ~ (f - W Xi)/K_v`` the weight law is a
gradient descent on the network error, ``W~' ~ -(k_W/K_v) Xi Xi^T W~``: the
output (the direction of ``Xi``) converges at ``k_W ||Xi||^2 / K_v`` (3-9 /s
on the paper's orbit with the defaults, ``||Xi||^2 = 2-5.6`` there), the shape of the function more
slowly, as the orbit revisits the nodes.  The e-modification holds the
weights to ``||W|| <~ ||Xi|| / eta_W`` (at equilibrium ``Xi r^T = eta_W ||r|| W``),
so ``eta_W`` must be small against ``||Xi|| / ||W*||``: the ARNN's 0.5 would
cap the output at a few N m.  The defaults ``k_W = 100``, ``eta_W = 1e-3`` are
justified in ``controller.parameters.RBFNN_PARAMETERS``.

Beyond five joints.  The full lattice has ``m^n`` nodes: 15,625 at ``n = 6`` and 78,125 at
``n = 7`` for the paper's five levels (``n m^n`` = 93,750 and 546,875 weights, against 375 at
``n = 3``).  From ``n = 6`` on (where ``n m^n``
exceeds :data:`MAX_WEIGHTS`) the lattice is truncated to two-joint interactions
(:func:`default_order`, :func:`controller.rbf.lattice_gaussian_basis`): 265 nodes for the UR5,
365 for the Panda, the one- and two-joint terms of the target ``f``; what the truncation leaves
out (three-joint and higher products) is left, as the velocity terms are, to ``K_v r + v``.
The full lattice stays the default up to ``n = 5``, so the paper's ``n = 3`` is unchanged.

The terms shared with the ARNN.  ``r`` equals the ARNN's ``z2``, the gain on it
is the ARNN's ``L2``, ``+ z1`` is the backstepping term of the ARNN's law (33)
and ``v`` its robust term (37), with the same defaults: the non-network part
of ``tau`` is exactly the PD baseline's ``L2 z2 + z1`` plus the ARNN's
``tau_SMC``, so a comparison of the three isolates the networks.  The ``z1``
term is not in Lewis's law; it costs nothing in his Lyapunov argument: with
``V = z1^T z1 / 2 + r^T M r / 2 + tr(W~^T W~) / (2 k_W)`` the ``z1^T r`` from
``z1' = r - Lambda z1`` cancels the ``-r^T z1`` of the closed loop, which is
the ARNN's backstepping step.
"""

from __future__ import annotations

import casadi

from controller import parameters
from controller.errors import DimensionError
from controller.rbf import lattice_gaussian_basis, lattice_size
from controller.robust import limit_torque, robust_term
from controller.symbolic import Q_D, TAU, Z1, ControllerFunctions, Signal, build_functions
from controller.trajectory import desired_trajectory

MODEL_IDENTIFIER = "RBFNNController"

#: Largest number of weights ``n m^n`` accepted (the generated C grows with it).
MAX_WEIGHTS = 20000

SIGNALS: tuple[Signal, ...] = (
    TAU, Q_D, Z1,
    Signal("z2", "joint", "rad/s", "Filtered tracking error r = z1' + L1 z1 (equals the ARNN's z2)."),
    Signal("y_hat", "joint", "N.m", "Network output W Xi(s), the approximation of the nonlinear term."),
    Signal("tau_smc", "joint", "N.m", "Robust term v = xi r/||r|| + eta_P sgn(r) (the ARNN's (37))."),
    Signal("W_norm", "scalar", "", "Frobenius norm of the weights W."),
)


#: Interaction order of the truncated lattice when the full one is too large (:func:`default_order`).
TRUNCATED_ORDER = 2


def default_order(n: int, m: int = 5) -> int | None:
    """The lattice used when none is asked for: the full one (``None``) while its ``n m^n`` weights
    fit :data:`MAX_WEIGHTS` (the paper's ``n = 3``: 375; up to ``n = 5``), else its truncation to
    two-joint interactions (:data:`TRUNCATED_ORDER`; ``n = 6``: 265 nodes, ``n = 7``: 365).

    Why two: the one-joint (additive) truncation, ``1 + n (m - 1)`` nodes, cannot represent a
    product of two joints' functions, and a serial arm's gravity and inertia are made of such
    products (``sin(q_2 + q_3) = sin q_2 cos q_3 + cos q_2 sin q_3``); three-joint interactions
    would take 2,605 nodes (18,235 weights) at ``n = 7``, 50 times the paper's network.
    """
    if n * lattice_size(n, m) <= MAX_WEIGHTS:
        return None
    return TRUNCATED_ORDER


def node_count(n: int, m: int = 5, order: int | None = None) -> int:
    """Nodes of the lattice over the ``n`` scaled positions, ``m`` levels each: ``m^n`` in full, or
    of its truncation to ``order``-joint interactions (:func:`controller.rbf.lattice_size`)."""
    return lattice_size(n, m, order)


def check_size(n: int, m: int, order: int | None = None) -> None:
    """Refuse bad ``n, m, order`` and lattices of more than :data:`MAX_WEIGHTS` weights ``n N``."""
    parameters.check_dimensions(n, m)
    if order is not None:
        if not (isinstance(order, int) and order >= 1):
            raise DimensionError(f"RBFNNController lattice order = {order!r}: give an integer >= 1 (or None: "
                                 "the full lattice)")
        if order < n and m % 2 == 0:
            raise DimensionError(f"RBFNNController: the lattice truncated to order {order} needs an odd number "
                                 f"of levels (a middle one), not m = {m}")
    N = node_count(n, m, order)
    if n * N > MAX_WEIGHTS:
        hint = (f"use fewer levels m (m <= {max(1, int((MAX_WEIGHTS / n) ** (1.0 / n)))} for n = {n}) or "
                f"a truncated lattice (order={TRUNCATED_ORDER}: {n * node_count(n, m, TRUNCATED_ORDER)} weights)"
                if order is None else "use a lower order or fewer levels m")
        raise DimensionError(
            f"RBFNNController with n = {n} joints, m = {m} levels and "
            f"{'the full lattice' if order is None else f'order {order}'} has n N = {n * N} weights, "
            f"more than {MAX_WEIGHTS}: {hint}"
        )


def state_names(n: int, m: int = 5, order: int | None = None) -> tuple[str, ...]:
    """``W[k,l]``: weight of node ``l`` (1..N) in the output of joint ``k``, ``l`` fastest."""
    N = node_count(n, m, order)
    return tuple(f"W[{k},{l}]" for k in range(1, n + 1) for l in range(1, N + 1))


def network_input(q, offset, scale):
    """The scaled positions ``s_i = (q_i - o_i) / rho_i`` the lattice is laid over."""
    return (q - offset) / scale


def law(t, x, u, p, n: int, m: int, order: int | None = None):
    """The Lewis-form RBFNN law on SX symbols (see the module docstring).

    The torque limit (``tau_limit > 0``) clips ``tau``; ``y_hat`` and
    ``tau_smc`` are reported unclipped, as for the ARNN.  ``order``: the lattice's
    truncation (:func:`controller.rbf.lattice_gaussian_basis`; ``None``: the full lattice).
    """
    P = parameters.split(MODEL_IDENTIFIER, p, n, m)
    N = node_count(n, m, order)
    q, qd = u[:n], u[n:]
    q_d, qd_d, qdd_d = desired_trajectory(
        t, P["traj_offset"], P["traj_amplitude"], P["traj_omega"], P["traj_phase"]
    )
    z1 = q_d - q
    z1_dot = qd_d - qd
    r = z1_dot + P["L1"] * z1
    s = network_input(q, P["rbf_q_offset"], P["rbf_q_range"])
    Xi = lattice_gaussian_basis(s, P["rbf_centre"], P["rbf_width"], order)
    W = [x[k * N:(k + 1) * N] for k in range(n)]
    f_hat = casadi.vertcat(*[casadi.dot(W[k], Xi) for k in range(n)])
    v = robust_term(r, P["eta_P"], P["xi"], P["boundary_layer"])
    tau = limit_torque(f_hat + P["L2"] * r + z1 + v, P["tau_limit"])
    r_norm = casadi.norm_2(r)
    xdot = casadi.vertcat(*[P["k_W"] * Xi * r[k] - P["eta_W"] * P["k_W"] * r_norm * W[k]
                            for k in range(n)])
    signals = {"tau": tau, "q_d": q_d, "z1": z1, "z2": r, "y_hat": f_hat, "tau_smc": v,
               "W_norm": casadi.norm_2(x)}
    return xdot, signals


def rbfnn_functions(n: int = 3, m: int = 5, order: int | None | str = "default") -> ControllerFunctions:
    """The RBFNN baseline as CasADi functions for ``n`` joints and ``m`` lattice levels.

    ``order``: ``None`` the full lattice (``m^n`` nodes), an integer ``r`` its truncation to
    ``r``-joint interactions, ``"default"`` :func:`default_order` (the full lattice up to ``n = 5``).
    """
    if order == "default":
        parameters.check_dimensions(n, m)
        order = default_order(n, m)
    check_size(n, m, order)
    return build_functions(MODEL_IDENTIFIER, lambda t, x, u, p, n_, m_: law(t, x, u, p, n_, m_, order), SIGNALS,
                           state_names(n, m, order), parameters.size(MODEL_IDENTIFIER, n, m), n, m)
