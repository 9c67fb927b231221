"""The study's figures label every variation and stay readable when there are many."""

from __future__ import annotations

import math

import pytest
from types import SimpleNamespace

from cosim.studies.plots import error_axes, error_figure
from cosim.studies.row import StudyRow


def fake_study(n_variations: int):
    groups, rows = [], []
    for v in range(n_variations):
        for scheme in ("gauss-seidel", "jacobi"):
            label = f"controller.L2={40 + v}"
            groups.append(SimpleNamespace(loop="pd", label="PD", variation=label, scheme=scheme,
                                          order=SimpleNamespace(p=math.nan, h_min=math.nan, h_max=math.nan)))
            for h in (1e-3, 5e-4, 2.5e-4):
                rows.append(StudyRow(key="k", loop="pd", label="PD", controller="PDController", variation=label,
                                     scheme=scheme, h=h, t_stop=1.0, phase="grid", n_steps=round(1.0 / h),
                                     e_successive=h * (1 + v / 10)))
    return SimpleNamespace(groups=groups, rows=rows)


def test_every_line_is_labelled_with_its_variation_and_scheme():
    study = fake_study(32)  # 64 lines, as the crossed example of the README gives
    plt, fig = error_axes(study)
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    plt.close(fig)
    assert len(labels) == 64 and len(set(labels)) == 64
    assert "controller.L2=71, jacobi" in labels
    assert ax.get_legend()._ncols >= 2  # many entries: the legend spreads over columns


def test_figure_file_is_written(tmp_path):
    path = error_figure(fake_study(3), tmp_path / "e.png")
    assert path.read_bytes()[:4] == b"\x89PNG"


def _ordered_study(n_variations: int):
    """Groups with a fitted order (its label 'p=...' at the fitted line), a stable set with a band and
    an island, every verdict, and a prediction."""
    from cosim.studies.stable_set import StableSet

    study = fake_study(n_variations)
    verdicts = ["stable", "diverged", "tracking-lost", "saturated", "excessive-torque", "growing-oscillation", "error"]
    for g in study.groups:
        g.order = SimpleNamespace(p=1.0, h_min=2.5e-4, h_max=1e-3)
        g.stable_set = StableSet()
        for j, h in enumerate((2.5e-4, 5e-4, 1e-3, 1.1e-3, 1.2e-3, 1.3e-3, 1.4e-3, 2e-3)):
            g.stable_set.add(h, "stable" if j in (0, 1, 2, 5) else verdicts[1 + j % 6], 2.0 if j < 3 else 10.0)
        g.prediction = SimpleNamespace(h_limit=0.9e-3)
    for i, r in enumerate(study.rows):
        r.verdict = verdicts[i % len(verdicts)]
    return study


@pytest.mark.parametrize("n_variations", [1, 32])
def test_the_study_figures_keep_legends_and_order_labels_inside_the_canvas(outside_canvas, n_variations):
    from cosim.studies.plots import stability_axes

    study = _ordered_study(n_variations)
    for build in (error_axes, stability_axes):
        plt, fig = build(study)
        try:
            problems = outside_canvas(fig)
            orders = [t.get_text() for ax in fig.axes for t in ax.texts if t.get_text().startswith("p=")]
        finally:
            plt.close(fig)
        assert not problems, (build.__name__, problems)
        if build is error_axes:
            assert len(orders) == 2 * n_variations  # one order label per line
