"""What the ARNN's networks learn under the e-modification: the cap on every weight, and the model they hold.

The cap
-------
Each weight of (38) obeys, with the inputs of one communication step held, a scalar affine law

.. math::

    \\dot w = -a(t)\\, w + b(t), \\qquad a = \\eta k \\|z_2\\| \\ge 0, \\qquad
    b = k\\, \\Xi_l\\, s_j\\, z_{2,k},

with ``s_j = alpha1'_j`` for ``W_M[k,j,l]``, ``alpha1_j`` for ``W_C[k,j,l]`` and 1 for ``W_G[k,l]``,
``W_F[k,l]`` (``k`` is the row's rate: ``k_X``, times ``k_joint[k]`` in the servo build).  Where ``z2 != 0``, ``|b| = a r`` with

.. math::

    r(t) = \\frac{\\Xi_l |s_j| |z_{2,k}|}{\\eta \\|z_2\\|} \\;\\le\\; \\frac{\\Xi_l |s_j|}{\\eta},

so ``d|w|/dt <= a (r - |w|)``: ``|w|`` cannot grow while it is above ``r``.  Hence, for every ``t``,

.. math::

    |w(t)| \\le \\max\\Big(|w(0)|,\\; \\sup_{0 \\le s \\le t} r(s)\\Big)           \\qquad \\text{(invariant)}

(the solution is ``w(t) = e^{-A(t)} w(0) + \\int_0^t e^{-(A(t) - A(s))} b(s)\\, ds`` with
``A = int a``, and ``int_0^t e^{-(A(t) - A(s))} a(s) ds = 1 - e^{-A(t)} <= 1``).  With the inputs
frozen, ``w`` tends to the fixed point ``w* = b / a = Xi_l s_j z2_k / (eta ||z2||)``, and while
``||z2||`` stays away from 0 the bound holds ultimately with ``limsup r`` in place of the sup.  What
the e-modification does *not* imply is the pointwise ``|w(t)| <= r(t)``: the weight lags its
moving fixed point.  The cap does not depend on the rate ``k``: it cancels.

For the G and F networks (``s_j = 1``, ``Xi_l <= 1``) every weight stays within ``1/eta`` of 0
(2 with the paper's eta = 0.5), so ``|G_hat_k| <= sum_l Xi_l |W_G[k,l]| <= ||Xi|| ||W_G[k]||``,
at most ``m / eta`` = 10 N m for ``m = 5`` nodes, and near ``||Xi||^2 / eta`` at the fixed point:
whatever the rate, the G network cannot carry the 30-50 N m of gravity on joint 1.

:func:`cap_check` evaluates the invariant step by step along a run recorded at every step;
:func:`learned_model` compares the networks' ``M_hat``, ``G_hat`` with the true ``M(q)``, ``G(q)`` of
the plant the run drove.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

#: The four weight blocks of the ARNN and the signal ``s_j`` of each (module docstring).
BLOCKS = ("W_M", "W_C", "W_G", "W_F")


def _vector(values: Mapping[str, float], base: str) -> np.ndarray:
    """``base[1]``, ``base[2]``, ... of a parameter mapping, in index order."""
    out, i = [], 1
    while f"{base}[{i}]" in values:
        out.append(float(values[f"{base}[{i}]"]))
        i += 1
    return np.array(out)


def _basis(s: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    """Eq. (22) for every row of ``s`` (T x inputs): ``exp(-||s - c_l 1||^2 / (2 d^2))``, T x m."""
    diff = s[:, None, :] - centres[None, :, None]
    return np.exp(-np.sum(diff * diff, axis=2) / (2.0 * width * width))


@dataclass(frozen=True)
class Signals:
    """What the laws see at the recorded instants: bases, errors and the weights, as arrays."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    z2: np.ndarray
    alpha1: np.ndarray
    alpha1_dot: np.ndarray
    Xi: Mapping[str, np.ndarray]
    W: Mapping[str, np.ndarray]
    eta: Mapping[str, float]
    W0: np.ndarray


def weight_names(n: int, m: int) -> list[str]:
    """The recorded names of the ARNN's weights (``controller.W_M[k,j,l]``, ...)."""
    from controller.arnn import weight_names as names  # the state layout of the controller

    return [f"controller.{w}" for w in names(n, m)]


def signals_of(result, controller: Mapping[str, float], n: int) -> Signals:
    """The :class:`Signals` of a recorded ARNN run (``controller``: its parameters in effect)."""
    t = result.time
    col = lambda name: np.asarray(result[name], dtype=float)  # noqa: E731
    q = np.column_stack([col(f"plant.q[{i}]") for i in range(1, n + 1)])
    qd = np.column_stack([col(f"plant.qd[{i}]") for i in range(1, n + 1)])
    z2 = np.column_stack([col(f"controller.z2[{i}]") for i in range(1, n + 1)])
    a, w, ph = (_vector(controller, b) for b in ("traj_amplitude", "traj_omega", "traj_phase"))
    L1 = _vector(controller, "L1")
    arg = t[:, None] * w[None, :] + ph[None, :]
    qd_d, qdd_d = a * w * np.cos(arg), -a * w * w * np.sin(arg)
    alpha1 = z2 + qd  # z2 = alpha1 - qd, eq. (8)
    alpha1_dot = qdd_d + L1 * (qd_d - qd)  # eq. (6) with the measured velocity
    centres, width = _vector(controller, "rbf_centre"), float(controller["rbf_width"])
    m = centres.size
    Xi = {"W_M": _basis(q, centres, width), "W_C": _basis(np.hstack([q, qd]), centres, width),
          "W_F": _basis(qd, centres, width)}
    Xi["W_G"] = Xi["W_M"]
    W = {"W_M": np.stack([col(f"controller.W_M[{k},{j},{l}]") for k in range(1, n + 1) for j in range(1, n + 1)
                          for l in range(1, m + 1)], 1).reshape(-1, n, n, m),
         "W_C": np.stack([col(f"controller.W_C[{k},{j},{l}]") for k in range(1, n + 1) for j in range(1, n + 1)
                          for l in range(1, m + 1)], 1).reshape(-1, n, n, m),
         "W_G": np.stack([col(f"controller.W_G[{k},{l}]") for k in range(1, n + 1) for l in range(1, m + 1)],
                         1).reshape(-1, n, m),
         "W_F": np.stack([col(f"controller.W_F[{k},{l}]") for k in range(1, n + 1) for l in range(1, m + 1)],
                         1).reshape(-1, n, m)}
    eta = {b: float(controller[f"eta_{b[-1]}"]) for b in BLOCKS}
    W0 = _vector(controller, "W0") if "W0[1]" in controller else np.zeros(m)
    return Signals(t, q, qd, z2, alpha1, alpha1_dot, Xi, W, eta, W0)


def fixed_point_ratio(sig: Signals, block: str, slack: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
    """``r = Xi_l |s_j| |z2_k| / (eta ||z2||)`` at each instant, shaped like the block's weights.

    ``slack`` (optional, ``{"s": T x n, "z2": T x n}``) widens ``|s_j|`` and ``|z2_k|`` by what they
    can change within one communication step (:func:`step_slack`), bounding ``r`` over the step.
    0 where ``z2 = 0`` (the law then leaves the weight alone).
    """
    slack = slack or {}
    z2 = np.abs(sig.z2) + slack.get("z2", 0.0)
    norm = np.maximum(np.linalg.norm(sig.z2, axis=1) - np.linalg.norm(slack.get("z2", np.zeros(1)), axis=-1), 0.0)
    # |z2_k| / ||z2|| <= 1; where ||z2|| may reach 0 within the step, only that bound is known
    unknown = 1.0 if "z2" in slack else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(norm[:, None] > 0, np.minimum(z2 / norm[:, None], 1.0), unknown)
    Xi = sig.Xi[block]
    eta = sig.eta[block]
    if block in ("W_G", "W_F"):
        return frac[:, :, None] * Xi[:, None, :] / eta
    s = sig.alpha1_dot if block == "W_M" else sig.alpha1
    s = np.abs(s) + slack.get("s_M" if block == "W_M" else "s_C", 0.0)
    return frac[:, :, None, None] * s[:, None, :, None] * Xi[:, None, None, :] / eta


def step_slack(controller: Mapping[str, float], h: float) -> dict[str, np.ndarray]:
    """How much ``|z2_k|``, ``|alpha1_j|`` and ``|alpha1'_j|`` can change within one held step ``h``.

    With ``q, qd`` held only the reference moves: ``dz2/dt = dalpha1/dt = qdd_d + L1 qd_d`` and
    ``dalpha1'/dt = q_d''' + L1 qdd_d``, at most ``a w^2 + L1 a w`` and ``a w^3 + L1 a w^2`` for
    ``q_d = o + a sin(w t + phi)``.
    """
    a, w, L1 = (_vector(controller, b) for b in ("traj_amplitude", "traj_omega", "L1"))
    a = np.abs(a)
    dz = h * (a * w * w + L1 * a * w)
    return {"z2": dz[None, :], "s_C": dz[None, :], "s_M": (h * (a * w ** 3 + L1 * a * w * w))[None, :]}


@dataclass(frozen=True)
class CapCheck:
    """The invariant of the module docstring along a run recorded at every step, per block.

    The invariant holds from any instant on, so it is checked step by step:
    ``|w(t_{i+1})| <= max(|w(t_i)|, r_i)`` with ``r_i`` the bound on ``r`` over the step from ``t_i``
    (inputs held at their ``t_i`` values; :func:`step_slack`), which implies it between any two
    instants.  ``worst`` is the largest ``|w(t_{i+1})| / max(|w(t_i)|, r_i)`` (<= 1 when the
    invariant holds, near 1 when the weights reach their cap); ``largest`` is ``max |w|``;
    ``pointwise`` the share of (instant, weight) pairs above the pointwise ``r(t)``, which the
    e-modification does not bound.
    """

    block: str
    largest: float
    worst: float
    pointwise: float


def cap_check(sig: Signals, slack: Mapping[str, np.ndarray]) -> dict[str, CapCheck]:
    """:class:`CapCheck` of every block of a run recorded at *every* communication point."""
    out = {}
    for block in BLOCKS:
        W = np.abs(sig.W[block])
        allowed = np.maximum(W[:-1], fixed_point_ratio(sig, block, slack)[:-1])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(allowed > 0, W[1:] / allowed, np.where(W[1:] > 0, np.inf, 0.0))
        point = fixed_point_ratio(sig, block)
        out[block] = CapCheck(block, float(W.max()), float(ratio.max()), float(np.mean(W > point * (1 + 1e-9))))
    return out


@functools.lru_cache(maxsize=4)
def _plant_model():
    from plant.paper import paper_arm  # the symbolic model; its parameters as the FMU's (tip or rod)

    return paper_arm("tip")


def true_model(q: np.ndarray, plant: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """``M(q)`` (T x n x n) and ``G(q)`` (T x n) of the paper's arm with the plant parameters
    ``plant`` (the FMU names: tip or rod links, any masses)."""
    model = _plant_model()
    p = np.array([float(plant[name]) for name in model.p_names])
    M = np.array([np.asarray(model.M_p(qi, p)) for qi in q])
    G = np.array([np.asarray(model.G_p(qi, p)).ravel() for qi in q])
    return M, G


@dataclass(frozen=True)
class LearnedModel:
    """The networks' model against the plant's, after ``t_from``: means and RMS per entry.

    ``M_hat_mean``, ``M_mean`` (n x n): time means of ``Mhat_kj = W_M[k,j] . Xi_M(q)`` and of the true
    ``M_kj(q)``; ``G_hat_rms``, ``G_rms`` (n): RMS of ``Ghat_k`` and of ``G_k(q)``; ``G_hat_max``:
    ``max |Ghat_k|`` over the whole run; ``G_cap``: ``m / eta_G``, the invariant's bound on it.
    """

    t_from: float
    M_hat_mean: np.ndarray
    M_mean: np.ndarray
    M_hat_std: np.ndarray
    G_hat_rms: np.ndarray
    G_rms: np.ndarray
    G_hat_max: np.ndarray
    G_cap: float

    def to_json(self) -> dict:
        return {"t_from": self.t_from, "M_hat_mean": self.M_hat_mean.tolist(), "M_mean": self.M_mean.tolist(),
                "M_hat_std": self.M_hat_std.tolist(), "G_hat_rms": self.G_hat_rms.tolist(),
                "G_rms": self.G_rms.tolist(), "G_hat_max": self.G_hat_max.tolist(), "G_cap": self.G_cap}


def estimates(sig: Signals) -> tuple[np.ndarray, np.ndarray]:
    """``M_hat`` (T x n x n) and ``G_hat`` (T x n) along the run, eqs. (29), (31)."""
    M_hat = np.einsum("tkjl,tl->tkj", sig.W["W_M"], sig.Xi["W_M"])
    G_hat = np.einsum("tkl,tl->tk", sig.W["W_G"], sig.Xi["W_G"])
    return M_hat, G_hat


def learned_model(sig: Signals, plant: Mapping[str, float], t_from: float) -> LearnedModel:
    """:class:`LearnedModel` of a run (``plant``: the plant parameters in effect)."""
    M_hat, G_hat = estimates(sig)
    sel = sig.t >= t_from - 1e-12
    M, G = true_model(sig.q[sel], plant)
    m = sig.Xi["W_G"].shape[1]
    return LearnedModel(float(t_from), M_hat[sel].mean(0), M.mean(0), M_hat[sel].std(0),
                        np.sqrt(np.mean(G_hat[sel] ** 2, 0)), np.sqrt(np.mean(G ** 2, 0)),
                        np.abs(G_hat).max(0), m / sig.eta["W_G"] if sig.eta["W_G"] > 0 else math.inf)
