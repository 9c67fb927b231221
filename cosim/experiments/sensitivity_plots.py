"""Figures of the sensitivity study, drawn from its record (``sensitivity.json``), as PNG.

``claims_by_reading.png``
    Per claim (column) and per choice of each varied reading (row): the share of the readings with
    that choice under which the claim is reproduced (colour), with the counts reproduced + partly.
``claims_metrics.png``
    Joint 1's metric of two claims under every reading, the ARNN's against the RBFNN's: the RMS
    error after the transient with the disturbance ("robust under the disturbance") and the torque's
    total variation per second ("smoother"); below the diagonal the ARNN's is the smaller.  Colour:
    the baseline's settings; marker: the RBF width.
``learned_model.png``
    The ARNN's ``Mhat_11`` against the true ``M_11(q)``, and ``Ghat_1`` against ``G_1(q)``, along the
    run of the project's reading (present when the study ran it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from cosim.experiments.plots import _pyplot, fitted_legend
from cosim.results.atomic import atomic_open

CLAIM_TITLES = {"converge": "errors converge", "faster": "faster than RBFNN", "smoother": "smoother force",
                "variation": "robust: parameters", "disturbance": "robust: disturbance"}


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb", encoding=None) as f:
        fig.savefig(f, format="png", dpi=110)
    return path


def by_reading_figure(record: Mapping):
    """The ``claims_by_reading`` figure (module docstring), not yet saved."""
    plt = _pyplot()
    claims = [c["key"] for c in record["claims"]]
    rows, share, text = [], [], []
    for r in record["varied"]:
        choices = record["claims"][0]["by_choice"][r]
        for choice in choices:
            rows.append(f"{r} = {choice}")
            line_share, line_text = [], []
            for c in record["claims"]:
                counts = c["by_choice"][r][choice]
                total = sum(counts.values())
                rep, part = counts.get("reproduced", 0), counts.get("partly", 0)
                line_share.append(rep / total if total else math.nan)
                line_text.append(f"{rep}+{part}\n/{total}")
            share.append(line_share)
            text.append(line_text)
    fig, ax = plt.subplots(figsize=(7.5, 0.42 * len(rows) + 1.6), layout="constrained")
    im = ax.imshow(np.array(share, dtype=float), cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    for i, line in enumerate(text):
        for j, t in enumerate(line):
            ax.text(j, i, t, ha="center", va="center", fontsize=6.5)
    ax.set_xticks(range(len(claims)), [CLAIM_TITLES.get(k, k) for k in claims], fontsize=8, rotation=20,
                  ha="right")
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    fig.colorbar(im, ax=ax, label="share reproduced", shrink=0.8)
    n = len(record["selections"])
    ax.set_title(f"Reproduced (+ partly) / readings with the choice, of {n} readings", fontsize=9)
    return fig


def metrics_figure(record: Mapping):
    """The ``claims_metrics`` figure (module docstring), not yet saved."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 4.2), layout="constrained")
    panels = (("disturbance", "ARNN", "RBFNN [3]", "RMS e after the transient, joint 1 (rad)"),
              ("smoother", "ARNN TV/s", "RBFNN [3] TV/s", "TV(tau)/s after the transient, joint 1 (N m/s)"))
    colours = {"tuned": "tab:blue", "held": "tab:red"}
    markers = {"1": "o", "7.07": "^"}
    seen = {}
    for ax, (key, a_label, r_label, title) in zip(axes, panels):
        xs, ys = [], []
        for sel in record["selections"]:
            values = sel["claims"][key]["values"]
            if a_label not in values or r_label not in values:
                continue
            x, y = values[r_label][0], values[a_label][0]
            if x is None or y is None or not (x > 0 and y > 0):
                continue
            base, width = sel["choices"].get("baseline", "tuned"), sel["choices"].get("width", "1")
            h = ax.scatter([x], [y], c=colours.get(base, "k"), marker=markers.get(width, "s"), s=22,
                           alpha=0.75, edgecolors="none")
            seen.setdefault(f"baseline={base}, width={width}", h)
            xs.append(x)
            ys.append(y)
        if xs:
            lo, hi = min(xs + ys) / 1.5, max(xs + ys) * 1.5
            ax.plot([lo, hi], [lo, hi], color="0.5", lw=0.8, ls="--")
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel("RBFNN [3]", fontsize=8)
        ax.set_ylabel("ARNN", fontsize=8)
        ax.set_title(title, fontsize=8)
        ax.tick_params(labelsize=7)
    if seen:
        fitted_legend(fig, list(seen.values()), list(seen), fontsize=7)
    return fig


def learned_figure(series: Mapping):
    """The ``learned_model`` figure (module docstring), not yet saved."""
    plt = _pyplot()
    t = np.asarray(series["t"])
    fig, axes = plt.subplots(2, 1, figsize=(8.0, 5.0), sharex=True, layout="constrained")
    for ax, (est, true, unit) in zip(axes, (("M_hat_11", "M_11", "kg m^2"), ("G_hat_1", "G_1", "N m"))):
        ax.plot(t, series[true], color="k", lw=1.0, label=f"{true} of the plant")
        ax.plot(t, series[est], color="tab:orange", lw=0.8, label=f"{est} of the ARNN")
        ax.set_ylabel(f"{true[0]}_11 [{unit}]" if true.startswith("M") else f"G_1 [{unit}]", fontsize=8)
        ax.legend(fontsize=7, loc="upper right")
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("t [s]", fontsize=8)
    axes[0].set_title("What the ARNN's networks hold against the plant's model (the project's reading)",
                      fontsize=9)
    return fig


def study_figures(record: Mapping, folder: Path) -> list[Path]:
    """Every figure of the module docstring the record allows, written into ``folder``."""
    plt = _pyplot()
    out = []
    makers = [("claims_metrics.png", metrics_figure)]
    if record.get("varied"):
        makers.insert(0, ("claims_by_reading.png", by_reading_figure))
    if record.get("default_series"):
        makers.append(("learned_model.png", lambda r: learned_figure(r["default_series"])))
    for name, make in makers:
        fig = make(record)
        try:
            out.append(_save(fig, Path(folder) / name))
        finally:
            plt.close(fig)
    return out
