"""The ARNN law: adaptive robust RBF-network backstepping control, eqs. (22)-(38).

State layout (the adaptive weights, node ``l`` of each starting at ``W0[l]``, 0 by default),
``n`` joints, ``m`` nodes:

============  =====================  =========================================
block         FMU names              index of entry (0-based, ``l`` fastest)
============  =====================  =========================================
``W_M``       ``W_M[k,j,l]``         ``((k-1) n + (j-1)) m + (l-1)``
``W_C``       ``W_C[k,j,l]``         ``n^2 m + ((k-1) n + (j-1)) m + (l-1)``
``W_G``       ``W_G[k,l]``           ``2 n^2 m + (k-1) m + (l-1)``
``W_F``       ``W_F[k,l]``           ``2 n^2 m + n m + (k-1) m + (l-1)``
============  =====================  =========================================

``W_M[k,j,:]`` is the weight vector of the element ``Mhat_kj`` over the basis
``Xi_M(q)``; likewise ``W_C`` over ``Xi_C(q, qd)``, ``W_G[k,:]`` over
``Xi_G(q)``, ``W_F[k,:]`` over ``Xi_F(qd)`` (the Ge-Lee partitioned form).
That is ``2 m n (n + 1)`` weights: 120 for ``n = 3, m = 5``.

Two FMUs come from this one law (:func:`law`, ``servo``):

``ARNNController``
    The paper's law exactly: the weights are the whole state, no servo-rate technique is in the
    generated code, so none costs an instruction.
``ARNNServoController``
    The same law with the servo-rate techniques of :mod:`controller.techniques` compiled in and
    switched by parameters (command filter, smooth projection, saturation with conditional
    adaptation; every switch 0 by default, and then its contribution is exactly 0).  After the
    weights come ``3 n`` states of the command filter
    (:func:`controller.techniques.command_filter_rhs`): ``alpha1_c[i]``, ``alpha1_c_dot[i]``,
    ``chi1[i]``; with ``command_filter = 0`` their derivatives are exactly 0.  The filter starts
    at ``alpha1_c(0) = q_d'(0)``, ``alpha1_c'(0) = q_d''(0)`` (the virtual control of a zero
    tracking error, known from the parameters), ``chi1(0) = 0``.

A switch read at run time makes CasADi generate both branches; compiling the techniques out of
the paper's FMU keeps its step as cheap as the paper's law alone.
"""

from __future__ import annotations

import casadi

from controller import parameters
from controller.rbf import gaussian_basis
from controller.robust import limit_torque, robust_term
from controller.techniques import command_filter_rhs, saturate, smooth_projection, unsaturated
from controller.symbolic import (
    Q_D, TAU, TAU_SMC, Z1, Z2, ControllerFunctions, Signal, build_functions,
)
from controller.tracking import backstepping_errors
from controller.trajectory import blended_trajectory, desired_trajectory
from controller.trajectory import reference as desired_reference

MODEL_IDENTIFIER = "ARNNController"
#: The same law with the servo-rate techniques compiled in (module docstring).
SERVO_IDENTIFIER = "ARNNServoController"

SIGNALS: tuple[Signal, ...] = (
    TAU, Q_D, Z1, Z2,
    Signal("y_hat", "joint", "N.m",
           "Network approximation y_hat = Mhat alpha1' + Chat alpha1 + Ghat + Fhat, eq. (35)."),
    TAU_SMC,
    Signal("W_norm_M", "scalar", "", "Frobenius norm of the weights W_M."),
    Signal("W_norm_C", "scalar", "", "Frobenius norm of the weights W_C."),
    Signal("W_norm_G", "scalar", "", "Frobenius norm of the weights W_G."),
    Signal("W_norm_F", "scalar", "", "Frobenius norm of the weights W_F."),
)


def weight_count(n: int, m: int = 5) -> int:
    """Number of adaptive weights, ``2 m n (n + 1)`` (120 for ``n = 3, m = 5``)."""
    return 2 * m * n * n + 2 * m * n


#: Base names of the command filter's states, after the weights.
FILTER_STATES = ("alpha1_c", "alpha1_c_dot", "chi1")


def weight_names(n: int, m: int = 5) -> tuple[str, ...]:
    """FMU names of the weights in state order (see the module docstring)."""
    names = []
    for block in ("W_M", "W_C"):
        names += [f"{block}[{k},{j},{l}]" for k in range(1, n + 1)
                  for j in range(1, n + 1) for l in range(1, m + 1)]
    for block in ("W_G", "W_F"):
        names += [f"{block}[{k},{l}]" for k in range(1, n + 1) for l in range(1, m + 1)]
    return tuple(names)


def state_names(n: int, m: int = 5, servo: bool = False) -> tuple[str, ...]:
    """FMU names of all states: the weights, then (``servo``) the command filter's (module docstring)."""
    if not servo:
        return weight_names(n, m)
    return weight_names(n, m) + tuple(f"{b}[{i}]" for b in FILTER_STATES for i in range(1, n + 1))


def initial_weights(p, n: int, m: int, servo: bool = False):
    """Start values of the weights: node ``l`` of every weight vector at ``W0[l]`` (0 by default)."""
    P = parameters.split(SERVO_IDENTIFIER if servo else MODEL_IDENTIFIER, p, n, m)
    return casadi.repmat(P["W0"], 2 * n * (n + 1), 1)


def initial_state(p, n: int, m: int):
    """Start values of the servo variant: weights at ``W0`` (0 by default), ``alpha1_c = q_r'(0)``,
    ``alpha1_c' = q_r''(0)``, ``chi1 = 0``, with ``q_r`` the reference the law tracks (:func:`reference`:
    ``q_d`` itself, or its blend-in from the start state)."""
    P = parameters.split(SERVO_IDENTIFIER, p, n, m)
    _, qd_r, qdd_r = reference(casadi.SX(0.0), P, servo=True)
    return casadi.vertcat(initial_weights(p, n, m, servo=True), qd_r, qdd_r, casadi.SX.zeros(n, 1))


def reference(t, P: dict, servo: bool = False, u=None, n: int = 0, trajectory: str = "paper"):
    """The reference the law tracks: the desired trajectory (the paper's sinusoid, or the held
    inputs ``q_d, qd_d, qdd_d`` in ``u``: :func:`controller.trajectory.reference`), or in the servo
    variant with the paper's trajectory its blend-in from the start state over ``blend_time``
    (:func:`controller.trajectory.blended_trajectory`; the trajectory itself with ``blend_time = 0``).
    Trajectory inputs are not blended: their source chooses where they start."""
    q_d, qd_d, qdd_d = desired_reference(t, u, P, n, trajectory)
    if not servo or trajectory == "inputs":
        return q_d, qd_d, qdd_d
    traj = (P["traj_offset"], P["traj_amplitude"], P["traj_omega"], P["traj_phase"])
    q_d0, qd_d0, _ = desired_trajectory(0.0, *traj)
    return blended_trajectory(t, q_d, qd_d, qdd_d, q_d0, qd_d0, P["q_start"], P["qd_start"], P["blend_time"])


def split_weights(x, n: int, m: int) -> tuple:
    """Cut the state into ``W_M``, ``W_C`` (each ``n*n`` rows of ``m``), ``W_G``, ``W_F`` (``n`` rows).

    Returns lists of ``m x 1`` SX columns: ``W_M[k*n + j]``, ``W_C[k*n + j]``,
    ``W_G[k]``, ``W_F[k]`` (0-based ``k, j``).
    """
    nm2 = n * n * m
    W_M = [x[(r * m):(r * m + m)] for r in range(n * n)]
    W_C = [x[nm2 + r * m:nm2 + r * m + m] for r in range(n * n)]
    W_G = [x[2 * nm2 + k * m:2 * nm2 + k * m + m] for k in range(n)]
    W_F = [x[2 * nm2 + n * m + k * m:2 * nm2 + n * m + k * m + m] for k in range(n)]
    return W_M, W_C, W_G, W_F


def network_inputs(q, qd, P) -> tuple:
    """The scaled inputs of the servo variant's networks, ``s_q = (q - o)/rho_q``, ``s_qd = qd/rho_qd``.

    ``o = rbf_q_offset``, ``rho_q = rbf_q_range``, ``rho_qd = rbf_qd_range`` (per joint).  Their
    defaults 0, 1, 1 give ``s_q = q`` and ``s_qd = qd`` exactly (IEEE: ``x - 0 = x``, ``x / 1 = x``),
    so the paper's law is unchanged bit for bit.

    Why the scaling.  The diagonal centres ``c_j 1`` of :func:`controller.rbf.gaussian_basis`
    suit the paper's arm, whose orbit ``|q_i| <= 1`` lies around the diagonal of ``[-1, 1]^3``.
    A 6- or 7-axis arm moves about the middle of each joint's range, which is not 0 for every
    joint (the Panda's joint 4 lives in ``[-3.07, -0.07]`` rad), with amplitudes that differ by
    joint; unscaled, its orbit lies far from every centre and the basis values are tiny (on the
    Panda's scenario orbit ``||Xi_M|| <= 0.062``, against up to 1.43 scaled, so the ideal weights
    are some 20 times larger and the gradient law, whose rate goes with ``||Xi||^2``, learns them
    some 400 times slower).  Scaled by the trajectory's offset and amplitude,
    each joint's orbit fills ``[-1, 1]`` as the paper's does.

    Why the width changes with ``n`` too (set by the servo design, not here): the squared distance
    of a point of the box to the diagonal grows like the number of coordinates, so over the ``2n``
    inputs of ``Xi_C`` the values shrink as ``exp(-2n/(6 d^2))``: along the robot scenario's
    orbits (:func:`controller.robot_tracking.tracking_scenario`) with the scaled inputs and
    ``d = 1``, ``min ||Xi_C||`` is 0.05 on the UR5 and 0.03 on the Panda (unscaled: 0.004 and
    0.005).  The design's ``d^2 = n/3`` keeps the exponent per coordinate what the paper's ``d = 1``
    gives at ``n = 3``: ``min ||Xi_C|| = 0.27`` on both arms, ``min ||Xi_M||`` 0.73 and 0.42.  The
    weight count ``2 m n (n + 1)`` grows only as ``n^2`` (560 at ``n = 7``): the partitioned
    networks have no lattice.
    """
    return (q - P["rbf_q_offset"]) / P["rbf_q_range"], qd / P["rbf_qd_range"]


def law(t, x, u, p, n: int, m: int, servo: bool = False, trajectory: str = "paper"):
    """The ARNN control law (33) and adaptation laws (38) on SX symbols.

    .. math::

        \\tau &= \\hat y + L_2 z_2 + z_1 + \\tau_{SMC}  &(33)\\\\
        \\hat y &= \\hat M \\dot\\alpha_1 + \\hat C \\alpha_1 + \\hat G + \\hat F,
        \\quad \\hat M_{kj} = W_{M,kj}^T \\Xi_M(q), \\;
        \\hat C_{kj} = W_{C,kj}^T \\Xi_C(q, \\dot q), \\;
        \\hat G_k = W_{G,k}^T \\Xi_G(q), \\; \\hat F_k = W_{F,k}^T \\Xi_F(\\dot q) &(29)-(32), (35)\\\\
        \\dot W_{M,kj} &= k_M \\Xi_M \\dot\\alpha_{1,j} z_{2,k} - \\eta_M k_M \\|z_2\\| W_{M,kj} &(38)\\\\
        \\dot W_{C,kj} &= k_C \\Xi_C \\alpha_{1,j} z_{2,k} - \\eta_C k_C \\|z_2\\| W_{C,kj} \\\\
        \\dot W_{G,k} &= k_G \\Xi_G z_{2,k} - \\eta_G k_G \\|z_2\\| W_{G,k} \\\\
        \\dot W_{F,k} &= k_F \\Xi_F z_{2,k} - \\eta_F k_F \\|z_2\\| W_{F,k}

    Readings of the printed text (see the README, section "The controllers"): the
    leakage ``eta k z2 W`` of (38) is ``eta k ||z2|| W`` (e-modification; the
    proof's step (42)-(43) needs the norm); ``tau_SMC`` is 0 where ``z2 = 0``.
    The torque limit (``tau_limit > 0``) clips ``tau`` after (33); ``y_hat``
    and ``tau_smc`` are reported unclipped.

    Servo-rate techniques (:mod:`controller.techniques`; each off by default,
    and then the expressions above are used unchanged, bit for bit):

    ``command_filter > 0``
        ``alpha1, alpha1'`` are replaced by the filter states
        ``alpha1_c, alpha1_c'``, ``z2`` by ``z2_c = alpha1_c - qd`` (reported as
        ``z2``) and the coupling ``z1`` of (33) by ``v1 = z1 - chi1``:
        ``tau = Mhat alpha1_c' + Chat alpha1_c + Ghat + Fhat + L2 z2_c + v1 + tau_SMC(z2_c)``,
        and the adaptation (38) uses ``alpha1_c', alpha1_c, z2_c``
        (Farrell et al. 2009, :func:`~controller.techniques.command_filter_rhs`).
    ``projection > 0``
        every weight update (38) passes through the smooth projection onto
        ``||W|| <= W_max`` (:func:`~controller.techniques.smooth_projection`).
    ``saturation > 0``
        ``tau_i`` is clipped to ``[-tau_max_i, tau_max_i]``, and the gradient
        terms of row ``k`` of (38) are dropped while joint ``k`` saturates
        (:func:`~controller.techniques.unsaturated`).
    ``blend_time > 0``
        the law tracks the reference blended in from the start state ``q_start, qd_start``
        (:func:`controller.trajectory.blended_trajectory`, reported as ``q_d``), so the start-up
        begins at zero tracking error instead of riding the torque limits.
    ``rbf_q_offset``, ``rbf_q_range``, ``rbf_qd_range``, ``k_joint``
        the networks take the scaled inputs of :func:`network_inputs` and row ``k``
        of (38) adapts at the rates ``k_M k_joint[k], k_C k_joint[k], k_G k_joint[k], k_F k_joint[k]``
        (defaults 0, 1, 1, 1: the paper's inputs and rates).
    ``boundary_layer > 0``
        the robust term's boundary layer (:func:`controller.robust.robust_term`):
        uniform ultimate boundedness of ``z2`` with a residual set of size of
        order ``phi`` instead of the paper's asymptotic convergence (Slotine &
        Li, *Applied Nonlinear Control*, 1991, chapter 7).

    :func:`controller.servo.servo_parameters` sets them for a sampling period
    and torque limits.

    Parameters
    ----------
    t, x, u, p
        Time, weights, ``u = (q, qd)`` (then ``q_d, qd_d, qdd_d`` for trajectory inputs),
        parameters in the order of ``controller.parameters.ARNN_PARAMETERS``.
    trajectory
        ``"paper"`` or ``"inputs"`` (:func:`controller.trajectory.reference`).
    n, m
        Joints and RBF nodes.

    Returns
    -------
    xdot, signals
        Weight derivatives and the dict of ``SIGNALS`` expressions.
    """
    P = parameters.split(SERVO_IDENTIFIER if servo else MODEL_IDENTIFIER, p, n, m)
    if not servo:
        return _law_at(t, x, u, P, n, m, servo, trajectory)
    # the servo variant's states follow the law at t - state_time_shift, its outputs the law at t
    xdot, _ = _law_at(t - P["state_time_shift"], x, u, P, n, m, servo, trajectory)
    _, signals = _law_at(t, x, u, P, n, m, servo, trajectory)
    return xdot, signals


def _law_at(t, x, u, P, n: int, m: int, servo: bool, trajectory: str = "paper"):
    """The body of :func:`law` at the time ``t`` of the reference, with the parameters ``P`` split."""
    q, qd = u[:n], u[n:2 * n]
    q_d, qd_d, qdd_d = reference(t, P, servo, u, n, trajectory)
    z1, alpha1, z2, alpha1_dot = backstepping_errors(q, qd, q_d, qd_d, qdd_d, P["L1"])
    alpha1, alpha1_dot, z2, v1, dx_filter = _command_filter(x, qd, z1, alpha1, alpha1_dot, z2, P, n, m, servo)
    Xi = _bases(q, qd, P, servo)
    W = split_weights(x, n, m)
    y_hat = _estimate(W, Xi, alpha1, alpha1_dot, n)
    tau, tau_smc, z2_learn = _torque(y_hat, z2, v1, P, servo)
    dW = _adaptation(W, Xi, alpha1, alpha1_dot, z2, z2_learn, P, n, servo)
    xdot = casadi.vertcat(*dW[0], *dW[1], *dW[2], *dW[3], *dx_filter)

    def frobenius(blocks):
        return casadi.sqrt(sum(casadi.sumsqr(b) for b in blocks))

    W_M, W_C, W_G, W_F = W
    signals = {
        "tau": tau, "q_d": q_d, "z1": z1, "z2": z2, "y_hat": y_hat, "tau_smc": tau_smc,
        "W_norm_M": frobenius(W_M), "W_norm_C": frobenius(W_C),
        "W_norm_G": frobenius(W_G), "W_norm_F": frobenius(W_F),
    }
    return xdot, signals


def _command_filter(x, qd, z1, alpha1, alpha1_dot, z2, P, n: int, m: int, servo: bool):
    """``alpha1, alpha1', z2``, the coupling ``v1`` of (33) and the filter's state derivatives.

    Off, or not compiled in (the paper's FMU): the paper's ``alpha1, alpha1', z2`` and ``v1 = z1``
    themselves, no filter states.  On: the filter states ``alpha1_c, alpha1_c'``,
    ``z2_c = alpha1_c - qd`` and ``v1 = z1 - chi1`` (:func:`law`)."""
    if not servo:
        return alpha1, alpha1_dot, z2, z1, []
    nw = weight_count(n, m)
    alpha1_c, alpha1_c_dot, chi1 = x[nw:nw + n], x[nw + n:nw + 2 * n], x[nw + 2 * n:nw + 3 * n]
    filtered = P["command_filter"] > 0
    d_alpha1_c, d_alpha1_c_dot, d_chi1 = command_filter_rhs(
        alpha1_c, alpha1_c_dot, chi1, alpha1, P["L1"], P["filter_omega"], P["filter_zeta"])
    zero = casadi.SX.zeros(n, 1)
    return (casadi.if_else(filtered, alpha1_c, alpha1),
            casadi.if_else(filtered, alpha1_c_dot, alpha1_dot),
            casadi.if_else(filtered, alpha1_c - qd, z2),
            casadi.if_else(filtered, z1 - chi1, z1),
            [casadi.if_else(filtered, d, zero) for d in (d_alpha1_c, d_alpha1_c_dot, d_chi1)])


def _bases(q, qd, P, servo: bool) -> tuple:
    """The Gaussian bases (22) ``Xi_M(q), Xi_C(q, qd), Xi_G(q), Xi_F(qd)`` of the four networks
    (the servo variant's over the scaled inputs of :func:`network_inputs`)."""
    centres, width = P["rbf_centre"], P["rbf_width"]
    s_q, s_qd = network_inputs(q, qd, P) if servo else (q, qd)
    Xi_M = gaussian_basis(s_q, centres, width)
    Xi_C = gaussian_basis(casadi.vertcat(s_q, s_qd), centres, width)
    Xi_G = Xi_M  # same input, centres and width: the same basis values, computed once
    Xi_F = gaussian_basis(s_qd, centres, width)
    return Xi_M, Xi_C, Xi_G, Xi_F


def _estimate(W: tuple, Xi: tuple, alpha1, alpha1_dot, n: int):
    """``y_hat = Mhat alpha1' + Chat alpha1 + Ghat + Fhat``, eqs. (29)-(32), (35)."""
    W_M, W_C, W_G, W_F = W
    Xi_M, Xi_C, Xi_G, Xi_F = Xi
    M_hat = casadi.vertcat(*[casadi.horzcat(*[casadi.dot(W_M[k * n + j], Xi_M) for j in range(n)])
                             for k in range(n)])
    C_hat = casadi.vertcat(*[casadi.horzcat(*[casadi.dot(W_C[k * n + j], Xi_C) for j in range(n)])
                             for k in range(n)])
    G_hat = casadi.vertcat(*[casadi.dot(W_G[k], Xi_G) for k in range(n)])
    F_hat = casadi.vertcat(*[casadi.dot(W_F[k], Xi_F) for k in range(n)])
    return casadi.mtimes(M_hat, alpha1_dot) + casadi.mtimes(C_hat, alpha1) + G_hat + F_hat


def _torque(y_hat, z2, v1, P, servo: bool):
    """``tau`` of (33) (saturated and limited), ``tau_SMC``, and the ``z2`` the adaptation learns
    from (with the saturation on: 0 in the rows of saturated joints)."""
    tau_smc = robust_term(z2, P["eta_P"], P["xi"], P["boundary_layer"])
    tau_law = y_hat + P["L2"] * z2 + v1 + tau_smc
    if not servo:
        return limit_torque(tau_law, P["tau_limit"]), tau_smc, z2
    saturating = P["saturation"] > 0
    tau = limit_torque(casadi.if_else(saturating, saturate(tau_law, P["tau_max"]), tau_law),
                       P["tau_limit"])
    # Adaptation (38); with the saturation on, no learning from saturated joints.
    z2_learn = casadi.if_else(saturating, z2 * unsaturated(tau_law, P["tau_max"]), z2)
    return tau, tau_smc, z2_learn


def _adaptation(W: tuple, Xi: tuple, alpha1, alpha1_dot, z2, z2_learn, P, n: int, servo: bool) -> tuple:
    """The weight updates (38), ``dW_M, dW_C, dW_G, dW_F``, with the leakage ``eta k ||z2|| W``;
    in the servo variant row ``k`` at the rates scaled by ``k_joint[k]`` and each update through
    the smooth projection (off: the updates themselves)."""
    W_M, W_C, W_G, W_F = W
    Xi_M, Xi_C, Xi_G, Xi_F = Xi
    z2_norm = casadi.norm_2(z2)

    # The rates of row k: the four rates of (38); the servo variant scales row k by k_joint[k]
    # (controller.parameters.K_JOINT: a rate factor per row, compiled into that variant only).
    def rates(name):
        return [P[name] * P["k_joint"][k] for k in range(n)] if servo else [P[name]] * n

    k_M, k_C, k_G, k_F = (rates(name) for name in ("k_M", "k_C", "k_G", "k_F"))
    dW_M = [k_M[k] * Xi_M * alpha1_dot[j] * z2_learn[k] - P["eta_M"] * k_M[k] * z2_norm * W_M[k * n + j]
            for k in range(n) for j in range(n)]
    dW_C = [k_C[k] * Xi_C * alpha1[j] * z2_learn[k] - P["eta_C"] * k_C[k] * z2_norm * W_C[k * n + j]
            for k in range(n) for j in range(n)]
    dW_G = [k_G[k] * Xi_G * z2_learn[k] - P["eta_G"] * k_G[k] * z2_norm * W_G[k] for k in range(n)]
    dW_F = [k_F[k] * Xi_F * z2_learn[k] - P["eta_F"] * k_F[k] * z2_norm * W_F[k] for k in range(n)]
    if not servo:
        return dW_M, dW_C, dW_G, dW_F
    projecting = P["projection"] > 0
    eps = P["projection_tolerance"]

    def project(Ws, dWs, W_max):
        return [smooth_projection(W, dW, W_max, eps, projecting) for W, dW in zip(Ws, dWs)]

    return (project(W_M, dW_M, P["W_max_M"]), project(W_C, dW_C, P["W_max_C"]),
            project(W_G, dW_G, P["W_max_G"]), project(W_F, dW_F, P["W_max_F"]))


def arnn_functions(n: int = 3, m: int = 5, servo: bool = False,
                   trajectory: str = "paper") -> ControllerFunctions:
    """The ARNN controller as CasADi functions ``ode``, ``output``, ``initial_state`` for ``n`` joints.

    ``servo`` compiles the servo-rate techniques in (``ARNNServoController``, module docstring);
    ``trajectory`` is ``"paper"`` or ``"inputs"`` (:mod:`controller.trajectory`).
    """
    parameters.check_dimensions(n, m)
    if not servo:
        return build_functions(MODEL_IDENTIFIER,
                               lambda t, x, u, p, n_, m_: law(t, x, u, p, n_, m_, trajectory=trajectory),
                               SIGNALS, state_names(n, m), parameters.size(MODEL_IDENTIFIER, n, m), n, m,
                               initial_state=lambda p: initial_weights(p, n, m), trajectory=trajectory)
    return build_functions(
        SERVO_IDENTIFIER,
        lambda t, x, u, p, n_, m_: law(t, x, u, p, n_, m_, servo=True, trajectory=trajectory), SIGNALS,
        state_names(n, m, servo=True), parameters.size(SERVO_IDENTIFIER, n, m), n, m,
        initial_state=lambda p: initial_state(p, n, m), trajectory=trajectory,
    )
