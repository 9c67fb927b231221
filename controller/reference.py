"""Plain numpy reference implementations of the four controllers, for the tests.

Written from the equations, separately from the CasADi code (no shared
helpers except the parameter table, which only names and orders the values).
Each ``*_reference(t, x, q, qd, P)`` takes the parameters as a dict of numpy
arrays (``ParameterSet`` indexing gives that) and returns ``(xdot, signals)``
with ``signals`` a dict of numpy arrays keyed like the CasADi law's.

:func:`rk4_held` integrates a reference over one communication step exactly
as the FMU runtime does: ``N`` classic RK4 steps of ``h / N`` with ``(q, qd)``
held and ``t`` advancing.
"""

from __future__ import annotations

import itertools
from typing import Callable, Mapping

import numpy as np


def basis(s: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Gaussian basis, eq. (22): ``Xi_j = exp(-sum_i (s_i - c_j)^2 / (2 d^2))``."""
    diff = s[None, :] - centres[:, None]
    return np.exp(-np.sum(diff * diff, axis=1) / (2.0 * width * width))


def trajectory(t: float, P: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q_d = o + a sin(w t + phi)`` and its analytic derivatives."""
    a, w = P["traj_amplitude"], P["traj_omega"]
    phase = w * t + P["traj_phase"]
    return P["traj_offset"] + a * np.sin(phase), a * w * np.cos(phase), -a * w * w * np.sin(phase)


def _errors(t, q, qd, P):
    q_d, qd_d, qdd_d = trajectory(t, P)
    z1 = q_d - q
    alpha1 = qd_d + P["L1"] * z1
    z2 = alpha1 - qd
    alpha1_dot = qdd_d + P["L1"] * (qd_d - qd)
    return q_d, z1, alpha1, z2, alpha1_dot


def _robust(z2, eta_P, xi, phi):
    """``xi z2/||z2|| + eta_P sgn(z2)``, with the optional boundary layer ``phi``."""
    norm = float(np.sqrt(np.sum(z2 * z2)))
    if phi > 0:
        unit = z2 / max(norm, phi)
        sgn = np.clip(z2 / phi, -1.0, 1.0)
    else:
        unit = z2 / norm if norm > 0 else np.zeros_like(z2)
        sgn = np.sign(z2)
    return xi * unit + eta_P * sgn


def _limit(tau, limit):
    return np.clip(tau, -limit, limit) if limit > 0 else tau


def _saturate(tau, P):
    """Per-joint clip to ``[-tau_max, tau_max]`` when ``saturation`` is on (absent: off)."""
    if "saturation" in P and _scalar(P, "saturation") > 0:
        return np.clip(tau, -np.asarray(P["tau_max"], float), np.asarray(P["tau_max"], float))
    return tau


def _scalar(P, name):
    return float(np.asarray(P[name]).reshape(-1)[0])


def _project(W: np.ndarray, dW: np.ndarray, W_max: float, eps: float) -> np.ndarray:
    """Smooth projection (Lavretsky & Wise 2013, chapter 11; ``f`` capped at 1) of each row of ``W`` (last axis)."""
    out = dW.copy()
    flat_W, flat_dW, flat_out = W.reshape(-1, W.shape[-1]), dW.reshape(-1, W.shape[-1]), out.reshape(-1, W.shape[-1])
    for w, d, o in zip(flat_W, flat_dW, flat_out):
        n2 = float(w @ w)
        f = ((1.0 + eps) * n2 - W_max * W_max) / (eps * W_max * W_max)
        r = float(w @ d)
        if f > 0 and r > 0:
            o[:] = d - min(f, 1.0) * r / n2 * w
    return out


def arnn_reference(t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
                   P: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """ARNN law (33), (35)-(38) with the state ``x`` laid out as in :mod:`controller.arnn`.

    ``x`` holds the ``2 m n (n + 1)`` weights, then the command filter's
    ``alpha1_c, alpha1_c', chi1``; given the weights only, the filter states
    are taken at their start values.  The servo-rate techniques
    (``command_filter``, ``projection``, ``saturation``; their defaults 0 are
    the paper's law) are written here from their equations
    (:mod:`controller.techniques`), in plain numpy, and so are the servo variant's scaled
    network inputs ``s_q = (q - rbf_q_offset)/rbf_q_range``, ``s_qd = qd/rbf_qd_range`` and
    its per-row rates ``k k_joint[k]`` (``k_joint``).
    """
    shift = _scalar(P, "state_time_shift") if "state_time_shift" in P else 0.0
    if shift != 0.0:  # the states follow the law at t - shift, the outputs the law at t
        return arnn_reference(t - shift, x, q, qd, {**P, "state_time_shift": 0.0})[0], \
            arnn_reference(t, x, q, qd, {**P, "state_time_shift": 0.0})[1]
    n = q.size
    m = np.asarray(P["rbf_centre"]).size
    q_d, z1, alpha1, z2, alpha1_dot = _errors(t, q, qd, P)
    servo = "command_filter" in P  # the servo variant's parameters (ARNNServoController)
    W, filter_states = _arnn_state(x, n, m, servo, P)
    alpha1, alpha1_dot, z2, v1, dx_filter = _arnn_filter(filter_states, qd, z1, alpha1, alpha1_dot, z2, P, servo)
    Xi = _arnn_bases(q, qd, P)
    y_hat = _arnn_estimate(W, Xi, alpha1, alpha1_dot)
    tau_smc = _robust(z2, P["eta_P"], _scalar(P, "xi"), _scalar(P, "boundary_layer"))
    tau_law = y_hat + P["L2"] * z2 + v1 + tau_smc
    z2_learn = z2
    if servo and _scalar(P, "saturation") > 0:
        tau_max = np.asarray(P["tau_max"], float)
        z2_learn = np.where(np.abs(tau_law) <= tau_max, z2, 0.0)
        tau_law = np.clip(tau_law, -tau_max, tau_max)
    tau = _limit(tau_law, _scalar(P, "tau_limit"))
    dW = _arnn_adaptation(W, Xi, alpha1, alpha1_dot, z2, z2_learn, P, servo)
    W_M, W_C, W_G, W_F = W
    xdot = np.concatenate([*(d.ravel() for d in dW), dx_filter])
    signals = {
        "tau": tau, "q_d": q_d, "z1": z1, "z2": z2, "y_hat": y_hat, "tau_smc": tau_smc,
        "W_norm_M": np.linalg.norm(W_M), "W_norm_C": np.linalg.norm(W_C),
        "W_norm_G": np.linalg.norm(W_G), "W_norm_F": np.linalg.norm(W_F),
    }
    return xdot, signals


def _arnn_state(x: np.ndarray, n: int, m: int, servo: bool, P) -> tuple[tuple, tuple]:
    """The weight blocks ``W_M (n, n, m), W_C (n, n, m), W_G (n, m), W_F (n, m)`` and the command
    filter's ``alpha1_c, alpha1_c', chi1`` (the weights only: the filter at its start values)."""
    nw = 2 * n * n * m + 2 * n * m
    if servo and x.size == nw:
        _, qd_d0, qdd_d0 = trajectory(0.0, P)
        x = np.concatenate([x, qd_d0, qdd_d0, np.zeros(n)])
    W_M = x[:n * n * m].reshape(n, n, m)
    W_C = x[n * n * m:2 * n * n * m].reshape(n, n, m)
    W_G = x[2 * n * n * m:2 * n * n * m + n * m].reshape(n, m)
    W_F = x[2 * n * n * m + n * m:nw].reshape(n, m)
    return (W_M, W_C, W_G, W_F), (x[nw:nw + n], x[nw + n:nw + 2 * n], x[nw + 2 * n:nw + 3 * n])


def _arnn_filter(filter_states: tuple, qd, z1, alpha1, alpha1_dot, z2, P, servo: bool):
    """The command filter: ``alpha1, alpha1', z2``, ``v1`` and the filter's state derivatives
    (off: the law's own, ``v1 = z1``, zero derivatives)."""
    a_c, a_c_dot, chi1 = filter_states
    n = qd.size
    if servo and _scalar(P, "command_filter") > 0:
        w, zeta = _scalar(P, "filter_omega"), _scalar(P, "filter_zeta")
        dx_filter = np.concatenate([a_c_dot, -2 * zeta * w * a_c_dot - w * w * (a_c - alpha1),
                                    -P["L1"] * chi1 - (a_c - alpha1)])
        return a_c, a_c_dot, a_c - qd, z1 - chi1, dx_filter
    return alpha1, alpha1_dot, z2, z1, np.zeros(3 * n) if servo else np.zeros(0)


def _arnn_bases(q, qd, P) -> tuple:
    """``Xi_M(q), Xi_C(q, qd), Xi_G(q), Xi_F(qd)``, eq. (22), over the servo variant's scaled
    inputs when it has them (absent: the paper's ``q, qd``)."""
    c = np.asarray(P["rbf_centre"], dtype=float)
    d = _scalar(P, "rbf_width")
    s_q = (q - P["rbf_q_offset"]) / P["rbf_q_range"] if "rbf_q_offset" in P else q
    s_qd = qd / P["rbf_qd_range"] if "rbf_qd_range" in P else qd
    return basis(s_q, c, d), basis(np.concatenate([s_q, s_qd]), c, d), basis(s_q, c, d), basis(s_qd, c, d)


def _arnn_estimate(W: tuple, Xi: tuple, alpha1, alpha1_dot) -> np.ndarray:
    """``y_hat = Mhat alpha1' + Chat alpha1 + Ghat + Fhat``, eqs. (29)-(32), (35)."""
    W_M, W_C, W_G, W_F = W
    Xi_M, Xi_C, Xi_G, Xi_F = Xi
    n = W_G.shape[0]
    M_hat = np.zeros((n, n))
    C_hat = np.zeros((n, n))
    for k in range(n):
        for j in range(n):
            M_hat[k, j] = W_M[k, j] @ Xi_M
            C_hat[k, j] = W_C[k, j] @ Xi_C
    return M_hat @ alpha1_dot + C_hat @ alpha1 + W_G @ Xi_G + W_F @ Xi_F


def _arnn_adaptation(W: tuple, Xi: tuple, alpha1, alpha1_dot, z2, z2_learn, P, servo: bool) -> tuple:
    """The weight updates (38) with the leakage ``eta k ||z2|| W``, row ``k`` at ``k_X k_joint[k]``,
    through the smooth projection when it is on."""
    W_M, W_C, W_G, W_F = W
    Xi_M, Xi_C, Xi_G, Xi_F = Xi
    n = W_G.shape[0]
    nz = np.linalg.norm(z2)
    # row k's rates: k_X k_joint[k] (k_joint absent: 1)
    k_joint = np.asarray(P["k_joint"], float) if "k_joint" in P else np.ones(n)
    k_M, k_C, k_G, k_F = (_scalar(P, s) * k_joint for s in ("k_M", "k_C", "k_G", "k_F"))
    e_M, e_C, e_G, e_F = (_scalar(P, s) for s in ("eta_M", "eta_C", "eta_G", "eta_F"))
    row3, row2 = (slice(None), None, None), (slice(None), None)
    dW_M = (k_M[row3] * np.einsum("l,j,k->kjl", Xi_M, alpha1_dot, z2_learn) - e_M * k_M[row3] * nz * W_M)
    dW_C = (k_C[row3] * np.einsum("l,j,k->kjl", Xi_C, alpha1, z2_learn) - e_C * k_C[row3] * nz * W_C)
    dW_G = k_G[row2] * np.outer(z2_learn, Xi_G) - e_G * k_G[row2] * nz * W_G
    dW_F = k_F[row2] * np.outer(z2_learn, Xi_F) - e_F * k_F[row2] * nz * W_F
    if servo and _scalar(P, "projection") > 0:
        eps = _scalar(P, "projection_tolerance")
        dW_M = _project(W_M, dW_M, _scalar(P, "W_max_M"), eps)
        dW_C = _project(W_C, dW_C, _scalar(P, "W_max_C"), eps)
        dW_G = _project(W_G, dW_G, _scalar(P, "W_max_G"), eps)
        dW_F = _project(W_F, dW_F, _scalar(P, "W_max_F"), eps)
    return dW_M, dW_C, dW_G, dW_F


def lattice_basis(s: np.ndarray, levels: np.ndarray, width: float, order: int | None = None) -> np.ndarray:
    """Gaussian nodes at every lattice point ``(levels[j_1], ..., levels[j_k])``, first coordinate slowest.

    ``Xi_l = exp(-||s - c_l||^2 / (2 d^2))`` with the centre vectors listed
    explicitly (``itertools.product``), not in the product form of the CasADi code.  ``order``:
    keep only the points whose level index differs from the middle one, ``(p - 1) / 2``, in at
    most ``order`` coordinates (the truncated lattice).
    """
    p = len(levels)
    index = [j for j in itertools.product(range(p), repeat=s.size)
             if order is None or sum(i != (p - 1) // 2 for i in j) <= order]
    centres = np.array([[levels[i] for i in j] for j in index], dtype=float).reshape(-1, s.size)
    diff = s[None, :] - centres
    return np.exp(-np.sum(diff * diff, axis=1) / (2.0 * width * width))


def rbfnn_reference(t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
                    P: Mapping[str, np.ndarray], order: int | None = None) -> tuple[np.ndarray, dict]:
    """Lewis-form RBFNN [3]: ``tau = W Xi(s) + K_v r + z1 + v``, ``s = (q - o)/rho`` on a lattice
    (``order``: truncated to ``order``-joint interactions, :func:`~controller.reference.lattice_basis`)."""
    n = q.size
    q_d, qd_d, qdd_d = trajectory(t, P)
    z1 = q_d - q
    z1_dot = qd_d - qd
    r = z1_dot + P["L1"] * z1
    s = (q - P["rbf_q_offset"]) / P["rbf_q_range"]
    Xi = lattice_basis(s, np.asarray(P["rbf_centre"], dtype=float), _scalar(P, "rbf_width"), order)
    W = x.reshape(n, Xi.size)
    f_hat = W @ Xi
    v = _robust(r, P["eta_P"], _scalar(P, "xi"), _scalar(P, "boundary_layer"))
    tau = _limit(f_hat + P["L2"] * r + z1 + v, _scalar(P, "tau_limit"))
    k_W, eta_W = _scalar(P, "k_W"), _scalar(P, "eta_W")
    xdot = (k_W * np.outer(r, Xi) - eta_W * k_W * np.linalg.norm(r) * W).ravel()
    signals = {"tau": tau, "q_d": q_d, "z1": z1, "z2": r, "y_hat": f_hat, "tau_smc": v,
               "W_norm": np.linalg.norm(W)}
    return xdot, signals


def backstepping_reference(t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
                           P: Mapping[str, np.ndarray], model: Mapping[str, Callable]) -> tuple[np.ndarray, dict]:
    """Law (18) with a known model: ``tau = M alpha1' + C alpha1 + G + F + L2 z2 + z1 + tau_SMC``.

    ``model`` maps ``"M", "C", "G", "F"`` to numeric callables of ``(q)``,
    ``(q, qd)``, ``(q)``, ``(qd)``.
    """
    q_d, z1, alpha1, z2, alpha1_dot = _errors(t, q, qd, P)
    y = (np.asarray(model["M"](q)) @ alpha1_dot + np.asarray(model["C"](q, qd)) @ alpha1
         + np.asarray(model["G"](q)).ravel() + np.asarray(model["F"](qd)).ravel())
    tau_smc = _robust(z2, P["eta_P"], _scalar(P, "xi"), _scalar(P, "boundary_layer"))
    tau = _limit(_saturate(y + P["L2"] * z2 + z1 + tau_smc, P), _scalar(P, "tau_limit"))
    return np.zeros(0), {"tau": tau, "q_d": q_d, "z1": z1, "z2": z2, "y_hat": y, "tau_smc": tau_smc}


def pd_reference(t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
                 P: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """``tau = L2 z2 + z1`` (law (33) without ``y_hat`` and ``tau_SMC``)."""
    q_d, z1, alpha1, z2, alpha1_dot = _errors(t, q, qd, P)
    tau = _limit(_saturate(P["L2"] * z2 + z1, P), _scalar(P, "tau_limit"))
    return np.zeros(0), {"tau": tau, "q_d": q_d, "z1": z1, "z2": z2}


def rk4_held(law: Callable, t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
             P: Mapping[str, np.ndarray], h: float, n_sub: int) -> np.ndarray:
    """Advance the weights over one communication step ``[t, t + h]`` with ``(q, qd)`` held.

    ``n_sub`` classic RK4 steps of ``dt = h / n_sub`` on ``x' = f(t, x)``,
    sub-step ``i`` starting at ``t + i dt``:

    .. math::

        x_{i+1} = x_i + \\frac{dt}{6}(k_1 + 2 k_2 + 2 k_3 + k_4)
    """
    dt = h / n_sub

    def f(tt, xx):
        return law(tt, xx, q, qd, P)[0]

    for i in range(n_sub):
        ti = t + i * dt
        k1 = f(ti, x)
        k2 = f(ti + 0.5 * dt, x + 0.5 * dt * k1)
        k3 = f(ti + 0.5 * dt, x + 0.5 * dt * k2)
        k4 = f(ti + dt, x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
