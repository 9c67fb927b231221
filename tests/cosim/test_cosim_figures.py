"""Every scenario figure keeps its title, legend and tick labels inside its canvas, and a clipped
torque panel quotes the metric table's peak."""

from __future__ import annotations

import re
from dataclasses import replace

import pytest

from cosim.experiments.experiment import run_cosim
from cosim.experiments.metrics import run_metrics
from cosim.experiments.plots import scenario_figure_set
from cosim.experiments.scenarios import get_scenario

T_STOP = 0.3


@pytest.fixture(scope="module")
def payload_results(paper_fmus):
    """The payload scenario's four labels (the longest of the scenarios, the legend that ran off the
    edge), each with a real 0.3 s run: the ARNN's (y_hat, tau_smc, learning) or the PD's."""
    sc = replace(get_scenario("payload"), transient=T_STOP / 2)
    by_controller = {r.controller: r for r in sc.runs}
    done = {ident: run_cosim(by_controller[ident], sc, paper_fmus, t_stop=T_STOP, progress=False)
            for ident in ("ARNNController", "PDController")}
    results = {r.label: done["PDController" if r.controller == "PDController" else "ARNNController"]
               for r in sc.runs}
    return sc, results


@pytest.mark.parametrize("n_runs", [1, 4])
def test_every_figure_keeps_its_legend_and_labels_inside_the_canvas(payload_results, outside_canvas, n_runs):
    import matplotlib.pyplot as plt

    sc, results = payload_results
    chosen = dict(list(results.items())[:n_runs])
    figures = scenario_figure_set(chosen, sc.title, sc.n_joints, t_max=T_STOP)
    assert set(figures) == {"tracking", "errors", "torques", "robust", "yhat", "learning"}
    try:
        for kind, fig in figures.items():
            assert not outside_canvas(fig), (kind, outside_canvas(fig))
            labels = {t.get_text() for leg in fig.legends for t in leg.get_texts()}
            assert labels and labels <= {*chosen, "desired"}, kind
            if kind in ("tracking", "errors", "torques"):  # the signals every run has
                assert set(chosen) <= labels, kind
    finally:
        for fig in figures.values():
            plt.close(fig)


def test_the_torque_panels_quote_the_peak_of_the_metric_table(payload_results):
    """The start-up peak of the clipped torque axis is the table's peak|tau| (every step, from the
    master's statistics), not the largest of the samples recorded every millisecond."""
    import matplotlib.pyplot as plt

    sc, results = payload_results
    label = next(k for k, r in results.items() if "ARNN" in k)
    fig = scenario_figure_set({label: results[label]}, sc.title, sc.n_joints, t_max=T_STOP)["torques"]
    try:
        notes = [t.get_text() for ax in fig.axes for t in ax.texts if t.get_text().startswith("axis clipped")]
    finally:
        plt.close("all")
    table = run_metrics(results[label], label, sc.n_joints, sc.transient)
    assert notes, "the ARNN's start-up peak clips the torque axis"
    for note in notes:
        value = float(re.search(r"= ([0-9.e+-]+) \(", note).group(1))
        joint = next(m for m in table if f"{m.peak_torque:.4g}" == f"{value:.4g}")
        assert joint.sampled == "every step" and f"({label})" in note
        recorded = max(abs(results[label][f"controller.tau[{joint.joint}]"]))
        assert recorded <= joint.peak_torque  # the recorded samples see at most the same peak
