"""What a learning controller's network has learned, along a run: its share of the torque and its error.

For a run whose controller outputs a network approximation ``y_hat`` (the ARNN's eq. (35), the
RBFNN's ``W Xi``), per joint ``i`` and per time bin ``B`` (0.25 s of recorded samples):

``share``
    :math:`\\mathrm{RMS}_B(\\hat y_i) / \\mathrm{RMS}_B(\\tau_i)`: how much of the torque the network
    carries (0 for a network that learned nothing).
``error``
    :math:`\\mathrm{RMS}_B(\\hat y_i - f_i)` (N m) against the true nonlinear term the network is
    there to replace,

    .. math::

        f = M(q)\\, \\ddot q_d + C(q, \\dot q)\\, \\dot q + G(q) + F(\\dot q),

    evaluated with the plant's own model (rebuilt from the run's plant parameters,
    :meth:`plant.Manipulator.from_parameters`) on the recorded ``q, qd``, and the desired
    acceleration of the controller's trajectory parameters.  It is what an exact-model law needs at
    zero tracking error; the ARNN's ``y_hat = Mhat alpha1' + Chat alpha1 + ...`` targets the same
    term plus ``L1``-terms in the tracking errors, which vanish as they converge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Width of a time bin (s).
BIN = 0.25


@dataclass(frozen=True)
class Learning:
    """Per-bin share and error of one run (arrays of shape ``(bins, n)``), the bins' centres ``t``."""

    t: np.ndarray
    share: np.ndarray
    error: np.ndarray

    def window(self, what: str, t_from: float, t_to: float = np.inf) -> np.ndarray:
        """RMS over the bins in ``[t_from, t_to)`` of ``"share"`` or ``"error"``, per joint."""
        sel = (self.t >= t_from) & (self.t < t_to)
        values = getattr(self, what)[sel]
        return np.sqrt(np.mean(values**2, axis=0)) if sel.any() else np.full(values.shape[1], np.nan)


def true_term(result, n: int) -> np.ndarray:
    """``f = M qdd_d + C qd + G + F`` along ``result`` (rows: recorded samples, columns: joints)."""
    import plant

    meta = result.metadata.get("parameters_in_effect", {})
    arm = plant.derive_model(plant.Manipulator.from_parameters(meta["plant"], strict=False))
    ctrl = meta["controller"]
    t = result.time
    amp = np.array([ctrl[f"traj_amplitude[{i}]"] for i in range(1, n + 1)])
    om = np.array([ctrl[f"traj_omega[{i}]"] for i in range(1, n + 1)])
    ph = np.array([ctrl[f"traj_phase[{i}]"] for i in range(1, n + 1)])
    qdd_d = -amp * om**2 * np.sin(om * t[:, None] + ph)
    q = np.column_stack([result[f"plant.q[{i}]"] for i in range(1, n + 1)])
    qd = np.column_stack([result[f"plant.qd[{i}]"] for i in range(1, n + 1)])
    K = len(t)
    M = np.asarray(arm.M.map(K)(q.T)).reshape(n, K, n)  # map stacks the n x n matrices side by side
    C = np.asarray(arm.C.map(K)(q.T, qd.T)).reshape(n, K, n)
    G = np.asarray(arm.G.map(K)(q.T)).T
    F = np.asarray(arm.F.map(K)(qd.T)).T
    return np.einsum("ktj,tj->tk", M, qdd_d) + np.einsum("ktj,tj->tk", C, qd) + G + F


def learning(result, n: int = 3) -> Learning | None:
    """The per-bin share and error of ``result``; ``None`` when its controller has no ``y_hat``."""
    if f"controller.y_hat[1]" not in result or len(result) < 2:
        return None
    t = result.time
    y = np.column_stack([result[f"controller.y_hat[{i}]"] for i in range(1, n + 1)])
    tau = np.column_stack([result[f"controller.tau[{i}]"] for i in range(1, n + 1)])
    f = true_term(result, n)
    edges = np.arange(t[0], t[-1] + BIN, BIN)
    centres, share, error = [], [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (t >= a) & (t < b)
        if sel.sum() < 2:
            continue
        rms = lambda x: np.sqrt(np.mean(x[sel] ** 2, axis=0))  # noqa: E731
        centres.append(0.5 * (a + b))
        share.append(rms(y) / np.maximum(rms(tau), 1e-300))
        error.append(rms(y - f))
    return Learning(np.array(centres), np.array(share), np.array(error))
