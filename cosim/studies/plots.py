"""Figures of a step-size study: deviation against h (log-log, fitted order) and the stability map.

Both keep their legends, order labels and tick labels inside the canvas (matplotlib's constrained
layout, the legends beside the panels).
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from cosim.results.atomic import atomic_write_bytes

_MARK = {"stable": ("o", "tab:green"), "growing-oscillation": ("d", "tab:olive"),
         "tracking-lost": ("s", "tab:orange"), "saturated": ("*", "tab:pink"), "excessive-torque": ("P", "tab:brown"),
         "diverged": ("x", "tab:red"), "error": ("^", "black")}


def _figure(*args, **kwargs):
    import matplotlib  # only when a figure is drawn: pyplot costs about a second to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.subplots(*args, layout="constrained", **kwargs)


def error_figure(study, path: str | Path) -> Path:
    """Max over joints of the successive difference ``e_h`` against ``h``, with the fitted order.

    One panel per loop (controller); in it one line per (variation, scheme), each labelled with
    both, so a study with many variations stays readable (the legend beside each panel, in as many
    columns as it needs).  The dashed line through a line's asymptotic range is ``c h^p`` with ``p``
    the observed order of the summary.
    """
    plt, fig = error_axes(study)
    return _save(plt, fig, path)


def error_axes(study):
    """``(pyplot, figure)`` of :func:`error_figure`, not yet saved."""
    loops = list(dict.fromkeys(g.loop for g in study.groups))
    per_loop = {lp: [g for g in study.groups if g.loop == lp] for lp in loops}
    most = max((len(v) for v in per_loop.values()), default=1)
    ncol = 1 + most // 12
    plt, (fig, axes) = _figure(len(loops) or 1, 1, figsize=(8 + 2.5 * ncol, 4.2 * max(1, len(loops))),
                               squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, lp in zip(axes[:, 0], loops):
        variations = list(dict.fromkeys(g.variation for g in per_loop[lp]))
        for g in per_loop[lp]:
            rows = [r for r in study.rows if (r.loop, r.variation, r.scheme) == (g.loop, g.variation, g.scheme)
                    and r.e_successive is not None]
            if not rows:
                continue
            h = np.array([r.h for r in rows])
            e = np.array([r.e_successive for r in rows])
            order = np.argsort(h)
            k = variations.index(g.variation)
            col = colors[k % len(colors)]
            marker = "osD^v<>ph*"[(k // len(colors)) % 10]
            ls = "-" if g.scheme == "gauss-seidel" else ":"
            ax.loglog(h[order], e[order], ls, marker=marker, ms=4, color=col, label=f"{g.variation}, {g.scheme}")
            o = g.order
            if math.isfinite(o.p):
                sel = (h >= o.h_min * 2 - 1e-15) & (h <= o.h_max + 1e-15)
                if sel.sum() >= 1:
                    c = float(np.exp(np.mean(np.log(e[sel]) - o.p * np.log(h[sel]))))
                    hh = np.array([o.h_min * 2, o.h_max])
                    ax.loglog(hh, c * hh**o.p, "--", color=col, lw=1, alpha=0.7)
                    mid = float(np.sqrt(hh[0] * hh[-1]))  # the middle of the fitted range, on a log axis
                    ax.annotate(f"p={o.p:.2f}", (mid, c * mid**o.p), xytext=(0, 3), textcoords="offset points",
                                ha="center", va="bottom", fontsize=7, color=col)
        ax.set_title(f"{per_loop[lp][0].label}: step-size convergence (dashed: fitted order)", fontsize=9)
        ax.set_xlabel("communication step h [s]")
        ax.set_ylabel(r"$e_h = \max_{i,t} |q_i^{(h)} - q_i^{(h/2)}|$ [rad]")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=ncol,
                      title="variation, scheme", title_fontsize=7)
    return plt, fig


def stability_figure(study, path: str | Path) -> Path:
    """Verdict of every run by group and ``h`` (log axis), the stable set, the guaranteed limit and
    the predicted one."""
    plt, fig = stability_axes(study)
    return _save(plt, fig, path)


def stability_axes(study):
    """``(pyplot, figure)`` of :func:`stability_figure`, not yet saved.

    Per group one row: a marker per judged step (its verdict; small: the grid's shorter runs),
    the stable intervals as green bars, the guaranteed limit as a blue bar (from its largest
    stable sample to the first unstable one above) and the predicted limit as a purple triangle.
    """
    plt, (fig, ax) = _figure(figsize=(10, 0.5 * max(3, len(study.groups)) + 1.5))
    seen = set()

    def label(key: str, text: str) -> str | None:
        first = key not in seen
        seen.add(key)
        return text if first else None

    for y, g in enumerate(study.groups):
        samples = g.stable_set.ordered()
        long = max((x.t_stop for x in samples), default=0.0)
        for x in samples:
            m, c = _MARK.get(x.verdict, ("?", "grey"))
            ax.semilogx([x.h], [y], m, color=c, ms=6 if x.t_stop >= long * (1 - 1e-9) else 3.5,
                        label=label(x.verdict, x.verdict), ls="none")
        for iv in g.stable_set.intervals():
            ax.plot([iv.lo, iv.hi], [y + 0.22, y + 0.22], "-", color="tab:green", lw=3, solid_capstyle="butt",
                    label=label("set", "stable set"))
        lim = g.stable_set.guaranteed()
        if lim is not None and lim[1] is not None:
            ax.plot([lim[0], lim[1]], [y + 0.22, y + 0.22], "-", color="tab:blue", lw=5,
                    label=label("lim", "guaranteed limit (bracket)"))
        p = g.prediction
        if p is not None and p.h_limit is not None:
            ax.plot([p.h_limit], [y - 0.25], "v", color="tab:purple", label=label("pred", "predicted (linearised)"))
    ax.set_yticks(range(len(study.groups)))
    ax.set_yticklabels([f"{g.label} / {g.scheme}" + (f" / {g.variation}" if g.variation != "nominal" else "")
                        for g in study.groups], fontsize=8)
    ax.set_xlabel("communication step h [s]")
    ax.set_title("Stability map (small markers: the grid's shorter runs)")
    ax.grid(True, axis="x", which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return plt, fig


def _save(plt, fig, path) -> Path:
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())
