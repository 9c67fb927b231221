"""Figures like the paper's Figures 4 and 5, as PNG (matplotlib, Agg backend).

Per scenario, one figure per quantity, one panel per joint, one line per run:

``<scenario>_tracking.png``  q_d and q (position tracking),
``<scenario>_errors.png``    tracking errors e = q_d - q (eq. (5)),
``<scenario>_torques.png``   control torques tau (eq. (33)),
``<scenario>_robust.png``    the robust term tau_smc (eq. (37)) of the runs that have it,
``<scenario>_yhat.png``      the approximation function y_hat (eqs. (35)/(36)) of the runs that have it.

A diverged run is drawn up to its last finite sample and labelled so.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from cosim.results.atomic import atomic_open
from cosim.experiments.metrics import tracking_error
from cosim.results.result import SimulationResult, qualified


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(label: str, result: SimulationResult) -> str:
    if result.diverged:
        return f"{label} (diverged at t={result.divergence.time:.3g} s)"
    if result.interrupted:
        return f"{label} (interrupted)"
    return label


def plot_joints(
    results: Mapping[str, SimulationResult],
    signal: Callable[[SimulationResult, int], np.ndarray | None],
    n_joints: int,
    ylabel: str,
    title: str,
    path: str | Path,
    reference: Callable[[SimulationResult, int], np.ndarray | None] | None = None,
    t_max: float | None = None,
    clip: bool = False,
) -> Path | None:
    """One panel per joint: ``signal(result, joint)`` of every run against time.

    Runs for which ``signal`` returns ``None`` are left out; if no run has
    the signal, no file is written and ``None`` is returned.  ``reference``
    (for example ``q_d``) is drawn once, dashed, from the first run.
    ``clip``: with the paper's gains the torques have a start-up peak up to
    a hundred times their later size (alpha1' is large while the weights
    are still zero); clip the axis to the 0.5-99.5 percentile band of the
    curves (plus margin) and write the true peak into the panel instead.
    """
    plt = _pyplot()
    curves = {
        label: [signal(r, j) for j in range(1, n_joints + 1)]
        for label, r in results.items()
        if len(r) and signal(r, 1) is not None
    }
    if not curves:
        return None
    fig, axes = plt.subplots(n_joints, 1, figsize=(8.0, 2.2 * n_joints + 0.6), sharex=True, squeeze=False)
    for j in range(n_joints):
        ax = axes[j, 0]
        if reference is not None:
            first = next(iter(results.values()))
            ref = reference(first, j + 1)
            if ref is not None:
                ax.plot(first.time, ref, "k--", lw=1.0, label="desired")
        for label, ys in curves.items():
            r = results[label]
            ax.plot(r.time, ys[j], lw=1.0, label=_label(label, r))
        if clip:
            _clip_axis(ax, [ys[j] for ys in curves.values()])
        ax.set_ylabel(f"{ylabel} {j + 1}")
        ax.grid(True, alpha=0.3)
        if t_max is not None:
            ax.set_xlim(0.0, t_max)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(title, fontsize=11)
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.955), ncol=len(labels), fontsize=8,
               frameon=False)
    axes[-1, 0].set_xlabel("time t [s]")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.93))
    path = Path(path)
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)
    return path


def _clip_axis(ax, ys: list[np.ndarray]) -> None:
    data = np.concatenate([y for y in ys if y.size])
    if data.size == 0:
        return
    lo, hi = np.percentile(data, [0.5, 99.5])
    span = max(hi - lo, 1e-12)
    lo, hi = lo - 0.15 * span, hi + 0.15 * span
    peak = float(np.max(np.abs(data)))
    if data.min() < lo or data.max() > hi:
        ax.set_ylim(lo, hi)
        ax.text(0.01, 0.97, f"axis clipped: start-up peak |value| = {peak:.3g}", transform=ax.transAxes,
                fontsize=7, va="top", ha="left", color="0.3")


def _maybe(result: SimulationResult, name: str) -> np.ndarray | None:
    return result[name] if name in result else None


def scenario_figures(
    results: Mapping[str, SimulationResult],
    scenario: str,
    title: str,
    n_joints: int,
    folder: str | Path,
    plant: str = "plant",
    controller: str = "controller",
    t_max: float | None = None,
) -> list[Path]:
    """Write the scenario's figures into ``folder`` (the five above, and ``<scenario>_learning.png``
    when a run's controller has a network); return the written paths."""
    folder = Path(folder)
    specs = [
        ("tracking", lambda r, j: _maybe(r, qualified(plant, f"q[{j}]")), "q [rad], joint",
         f"{title}: position tracking",
         lambda r, j: _maybe(r, qualified(controller, f"q_d[{j}]")), False),
        ("errors", lambda r, j: tracking_error(r, j, plant, controller), "e [rad], joint",
         f"{title}: tracking errors e = q_d - q", None, False),
        ("torques", lambda r, j: _maybe(r, qualified(controller, f"tau[{j}]")), "tau [N m], joint",
         f"{title}: control torques", None, True),
        ("robust", lambda r, j: _maybe(r, qualified(controller, f"tau_smc[{j}]")), "tau_smc [N m], joint",
         f"{title}: robust term tau_smc (37)", None, False),
        ("yhat", lambda r, j: _maybe(r, qualified(controller, f"y_hat[{j}]")), "y_hat [N m], joint",
         f"{title}: approximation function y_hat (35)", None, True),
    ]
    written = []
    for kind, sig, ylabel, ttl, ref, clip in specs:
        p = plot_joints(results, sig, n_joints, ylabel, ttl, folder / f"{scenario}_{kind}.png", ref, t_max, clip)
        if p is not None:
            written.append(p)
    learned = learning_figure(results, scenario, title, n_joints, folder)
    if learned is not None:
        written.append(learned)
    return written


def learning_figure(results: Mapping[str, SimulationResult], scenario: str, title: str, n_joints: int,
                    folder: str | Path) -> Path | None:
    """``<scenario>_learning.png``: each learning run's network share of the torque and its error
    against the true term over time (:mod:`cosim.experiments.learning`); ``None`` if no run learns."""
    from cosim.experiments.learning import learning

    curves = {label: learning(r, n_joints) for label, r in results.items()}
    curves = {k: v for k, v in curves.items() if v is not None and len(v.t)}
    if not curves:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(2, n_joints, figsize=(4.2 * n_joints, 6.4), sharex=True, squeeze=False)
    for label, lc in curves.items():
        for j in range(n_joints):
            axes[0, j].plot(lc.t, lc.share[:, j], label=label)
            axes[1, j].semilogy(lc.t, np.maximum(lc.error[:, j], 1e-6), label=label)
    for j in range(n_joints):
        axes[0, j].set_title(f"joint {j + 1}", fontsize=9)
        axes[0, j].set_ylabel("RMS(y_hat) / RMS(tau)" if j == 0 else "")
        axes[1, j].set_ylabel("RMS(y_hat - f) [N m]" if j == 0 else "")
        axes[1, j].set_xlabel("t [s]")
        for row in range(2):
            axes[row, j].grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"{title}: what the networks learn (0.25 s bins; f = M qdd_d + C qd + G + F)", fontsize=10)
    fig.tight_layout()
    path = Path(folder) / f"{scenario}_learning.png"
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)
    return path
