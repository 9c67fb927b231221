"""Figures like the paper's Figures 4 and 5, as PNG (matplotlib, Agg backend).

Per scenario, one figure per quantity, one panel per joint, one line per run:

``<scenario>_tracking.png``  q_d and q (position tracking),
``<scenario>_errors.png``    tracking errors e = q_d - q (eq. (5)),
``<scenario>_torques.png``   control torques tau (eq. (33)),
``<scenario>_robust.png``    the robust term tau_smc (eq. (37)) of the runs that have it,
``<scenario>_yhat.png``      the approximation function y_hat (eqs. (35)/(36)) of the runs that have it.

A diverged run is drawn up to its last finite sample and labelled so.  Every figure keeps its
title, legend and tick labels inside its canvas: the layout is matplotlib's constrained layout,
and the legend takes as many columns as fit in the figure's width.  A torque panel whose axis is
clipped to the bulk of the curves names the start-up peak with the statistic of the metric table
(``peak|tau|``: every communication step, from the master's window statistics), not the largest
recorded sample.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from cosim.experiments.learning import learning
from cosim.experiments.metrics import tracking_error
from cosim.results.atomic import atomic_open
from cosim.results.result import SimulationResult, qualified

#: A signal of a run per joint (1-based): its samples at the recorded times, or ``None``.
Signal = Callable[[SimulationResult, int], "np.ndarray | None"]
#: A run's peak magnitude of a signal per joint from the master's every-step statistics, or ``None``.
Peak = Callable[[SimulationResult, int], "float | None"]


def _pyplot():
    import matplotlib  # only when a figure is drawn: pyplot costs about a second to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _label(label: str, result: SimulationResult) -> str:
    if result.diverged:
        return f"{label} (diverged at t={result.divergence.time:.3g} s)"
    if result.interrupted:
        return f"{label} (interrupted)"
    return label


def fitted_legend(fig, handles, labels, fontsize: float = 8):
    """A legend above the panels, in as many columns as fit in the figure's width (one per entry
    at most); constrained layout then keeps the panels below it."""
    for ncols in range(len(labels), 0, -1):
        legend = fig.legend(handles, labels, loc="outside upper center", ncols=ncols, fontsize=fontsize,
                            frameon=False)
        fig.draw_without_rendering()
        box, canvas = legend.get_window_extent(), fig.bbox
        if ncols == 1 or (box.x0 >= canvas.x0 and box.x1 <= canvas.x1):
            return legend
        legend.remove()
    return None


def joints_figure(
    results: Mapping[str, SimulationResult],
    signal: Signal,
    n_joints: int,
    ylabel: str,
    title: str,
    reference: Signal | None = None,
    t_max: float | None = None,
    clip: bool = False,
    peak: Peak | None = None,
):
    """One panel per joint: ``signal(result, joint)`` of every run against time, not yet saved.

    Runs for which ``signal`` returns ``None`` are left out; if no run has the signal, ``None`` is
    returned.  ``reference`` (for example ``q_d``) is drawn once, dashed, from the first run.
    ``clip``: with the paper's gains the torques have a start-up peak up to a hundred times their
    later size (alpha1' is large while the weights are still zero); clip the axis to the 0.5-99.5
    percentile band of the curves (plus margin) and write the peak into the panel instead:
    ``peak(result, joint)`` when given (the every-step statistic of the tables), else the largest
    recorded sample.
    """
    curves = {label: [signal(r, j) for j in range(1, n_joints + 1)]
              for label, r in results.items() if len(r) and signal(r, 1) is not None}
    if not curves:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(n_joints, 1, figsize=(8.0, 2.2 * n_joints + 0.8), sharex=True, squeeze=False,
                             layout="constrained")
    for j in range(n_joints):
        ax = axes[j, 0]
        if reference is not None:
            first = next(iter(results.values()))
            ref = reference(first, j + 1)
            if ref is not None:
                ax.plot(first.time, ref, "k--", lw=1.0, label="desired")
        for label, ys in curves.items():
            ax.plot(results[label].time, ys[j], lw=1.0, label=_label(label, results[label]))
        if clip:
            peaks = {label: _peak(results[label], j + 1, ys[j], peak) for label, ys in curves.items()}
            _clip_axis(ax, [ys[j] for ys in curves.values()], peaks, measured=peak is not None)
        ax.set_ylabel(f"{ylabel} {j + 1}")
        ax.grid(True, alpha=0.3)
        if t_max is not None:
            ax.set_xlim(0.0, t_max)
    fig.suptitle(title, fontsize=11)
    fitted_legend(fig, *axes[0, 0].get_legend_handles_labels())
    axes[-1, 0].set_xlabel("time t [s]")
    return fig


def save_figure(fig, path: str | Path) -> Path:
    """``fig`` as a PNG at ``path`` (written atomically), then closed."""
    path = Path(path)
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format="png", dpi=110)
    _pyplot().close(fig)
    return path


def _peak(result: SimulationResult, joint: int, samples: np.ndarray, peak: Peak | None) -> float:
    value = peak(result, joint) if peak is not None else None
    return float(np.max(np.abs(samples))) if value is None else float(value)


def _clip_axis(ax, ys: list[np.ndarray], peaks: Mapping[str, float], measured: bool) -> None:
    data = np.concatenate([y for y in ys if y.size])
    if data.size == 0:
        return
    lo, hi = np.percentile(data, [0.5, 99.5])
    span = max(hi - lo, 1e-12)
    lo, hi = lo - 0.15 * span, hi + 0.15 * span
    if data.min() < lo or data.max() > hi:
        ax.set_ylim(lo, hi)
        who, value = max(peaks.items(), key=lambda kv: kv[1])
        where = "" if measured else ", recorded samples"
        ax.text(0.01, 0.97, f"axis clipped: start-up peak |value| = {value:.4g} ({who}{where})",
                transform=ax.transAxes, fontsize=7, va="top", ha="left", color="0.3")


def torque_peak(result: SimulationResult, joint: int) -> float | None:
    """The largest ``|tau_joint|`` of the whole run at every communication step (the metric table's
    ``peak|tau|``, :mod:`cosim.experiments.metrics`), ``None`` without the master's statistics."""
    window = result.metadata.get("window") or {}
    w = (window.get("signals") or {}).get(qualified("plant", f"tau[{joint}]"))
    return None if w is None or window.get("t_from") is None else w.get("max_abs_run")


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
    written = []
    for kind, fig in scenario_figure_set(results, title, n_joints, plant, controller, t_max).items():
        written.append(save_figure(fig, folder / f"{scenario}_{kind}.png"))
    return written


def scenario_figure_set(results: Mapping[str, SimulationResult], title: str, n_joints: int,
                        plant: str = "plant", controller: str = "controller", t_max: float | None = None) -> dict:
    """Kind (``"tracking"``, ``"errors"``, ...) -> the figure, for the kinds some run has (not saved)."""
    specs = [
        ("tracking", lambda r, j: _maybe(r, qualified(plant, f"q[{j}]")), "q [rad], joint",
         f"{title}: position tracking", lambda r, j: _maybe(r, qualified(controller, f"q_d[{j}]")), False, None),
        ("errors", lambda r, j: tracking_error(r, j, plant, controller), "e [rad], joint",
         f"{title}: tracking errors e = q_d - q", None, False, None),
        ("torques", lambda r, j: _maybe(r, qualified(controller, f"tau[{j}]")), "tau [N m], joint",
         f"{title}: control torques", None, True, torque_peak),
        ("robust", lambda r, j: _maybe(r, qualified(controller, f"tau_smc[{j}]")), "tau_smc [N m], joint",
         f"{title}: robust term tau_smc (37)", None, False, None),
        ("yhat", lambda r, j: _maybe(r, qualified(controller, f"y_hat[{j}]")), "y_hat [N m], joint",
         f"{title}: approximation function y_hat (35)", None, True, None),
    ]
    figures = {}
    for kind, sig, ylabel, ttl, ref, clip, peak in specs:
        fig = joints_figure(results, sig, n_joints, ylabel, ttl, ref, t_max, clip, peak)
        if fig is not None:
            figures[kind] = fig
    learned = learning_axes(results, title, n_joints)
    if learned is not None:
        figures["learning"] = learned
    return figures


def learning_figure(results: Mapping[str, SimulationResult], scenario: str, title: str, n_joints: int,
                    folder: str | Path) -> Path | None:
    """``<scenario>_learning.png``: each learning run's network share of the torque and its error
    against the true term over time (:mod:`cosim.experiments.learning`); ``None`` if no run learns."""
    fig = learning_axes(results, title, n_joints)
    return None if fig is None else save_figure(fig, Path(folder) / f"{scenario}_learning.png")


def learning_axes(results: Mapping[str, SimulationResult], title: str, n_joints: int):
    """The figure of :func:`learning_figure`, not saved (``None`` if no run learns)."""
    curves = {label: learning(r, n_joints) for label, r in results.items()}
    curves = {k: v for k, v in curves.items() if v is not None and len(v.t)}
    if not curves:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(2, n_joints, figsize=(4.2 * n_joints, 6.6), sharex=True, squeeze=False,
                             layout="constrained")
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
    fig.suptitle(f"{title}: what the networks learn (0.25 s bins; f = M qdd_d + C qd + G + F)", fontsize=10)
    fitted_legend(fig, *axes[0, 0].get_legend_handles_labels(), fontsize=7)
    return fig
