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


def _scalar(P, name):
    return float(np.asarray(P[name]).reshape(-1)[0])


def arnn_reference(t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
                   P: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """ARNN law (33), (35)-(38) with weights ``x`` laid out as in :mod:`controller.arnn`."""
    n = q.size
    c = np.asarray(P["rbf_centre"], dtype=float)
    m = c.size
    d = _scalar(P, "rbf_width")
    W_M = x[:n * n * m].reshape(n, n, m)
    W_C = x[n * n * m:2 * n * n * m].reshape(n, n, m)
    W_G = x[2 * n * n * m:2 * n * n * m + n * m].reshape(n, m)
    W_F = x[2 * n * n * m + n * m:].reshape(n, m)

    q_d, z1, alpha1, z2, alpha1_dot = _errors(t, q, qd, P)
    Xi_M = basis(q, c, d)
    Xi_C = basis(np.concatenate([q, qd]), c, d)
    Xi_G = basis(q, c, d)
    Xi_F = basis(qd, c, d)

    M_hat = np.zeros((n, n))
    C_hat = np.zeros((n, n))
    for k in range(n):
        for j in range(n):
            M_hat[k, j] = W_M[k, j] @ Xi_M
            C_hat[k, j] = W_C[k, j] @ Xi_C
    G_hat = W_G @ Xi_G
    F_hat = W_F @ Xi_F
    y_hat = M_hat @ alpha1_dot + C_hat @ alpha1 + G_hat + F_hat

    tau_smc = _robust(z2, P["eta_P"], _scalar(P, "xi"), _scalar(P, "boundary_layer"))
    tau = _limit(y_hat + P["L2"] * z2 + z1 + tau_smc, _scalar(P, "tau_limit"))

    nz = np.linalg.norm(z2)
    k_M, k_C, k_G, k_F = (_scalar(P, s) for s in ("k_M", "k_C", "k_G", "k_F"))
    e_M, e_C, e_G, e_F = (_scalar(P, s) for s in ("eta_M", "eta_C", "eta_G", "eta_F"))
    dW_M = k_M * np.einsum("l,j,k->kjl", Xi_M, alpha1_dot, z2) - e_M * k_M * nz * W_M
    dW_C = k_C * np.einsum("l,j,k->kjl", Xi_C, alpha1, z2) - e_C * k_C * nz * W_C
    dW_G = k_G * np.outer(z2, Xi_G) - e_G * k_G * nz * W_G
    dW_F = k_F * np.outer(z2, Xi_F) - e_F * k_F * nz * W_F
    xdot = np.concatenate([dW_M.ravel(), dW_C.ravel(), dW_G.ravel(), dW_F.ravel()])
    signals = {
        "tau": tau, "q_d": q_d, "z1": z1, "z2": z2, "y_hat": y_hat, "tau_smc": tau_smc,
        "W_norm_M": np.linalg.norm(W_M), "W_norm_C": np.linalg.norm(W_C),
        "W_norm_G": np.linalg.norm(W_G), "W_norm_F": np.linalg.norm(W_F),
    }
    return xdot, signals


def lattice_basis(s: np.ndarray, levels: np.ndarray, width: float) -> np.ndarray:
    """Gaussian nodes at every lattice point ``(levels[j_1], ..., levels[j_k])``, first coordinate slowest.

    ``Xi_l = exp(-||s - c_l||^2 / (2 d^2))`` with the centre vectors listed
    explicitly (``itertools.product``), not in the product form of the CasADi code.
    """
    import itertools

    centres = np.array(list(itertools.product(levels, repeat=s.size)), dtype=float).reshape(-1, s.size)
    diff = s[None, :] - centres
    return np.exp(-np.sum(diff * diff, axis=1) / (2.0 * width * width))


def rbfnn_reference(t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
                    P: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """Lewis-form RBFNN [3]: ``tau = W Xi(s) + K_v r + z1 + v``, ``s = (q - o)/rho`` on a lattice."""
    n = q.size
    q_d, qd_d, qdd_d = trajectory(t, P)
    z1 = q_d - q
    z1_dot = qd_d - qd
    r = z1_dot + P["L1"] * z1
    s = (q - P["rbf_q_offset"]) / P["rbf_q_range"]
    Xi = lattice_basis(s, np.asarray(P["rbf_centre"], dtype=float), _scalar(P, "rbf_width"))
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
    tau = _limit(y + P["L2"] * z2 + z1 + tau_smc, _scalar(P, "tau_limit"))
    return np.zeros(0), {"tau": tau, "q_d": q_d, "z1": z1, "z2": z2, "y_hat": y, "tau_smc": tau_smc}


def pd_reference(t: float, x: np.ndarray, q: np.ndarray, qd: np.ndarray,
                 P: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """``tau = L2 z2 + z1`` (law (33) without ``y_hat`` and ``tau_SMC``)."""
    q_d, z1, alpha1, z2, alpha1_dot = _errors(t, q, qd, P)
    tau = _limit(P["L2"] * z2 + z1, _scalar(P, "tau_limit"))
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
