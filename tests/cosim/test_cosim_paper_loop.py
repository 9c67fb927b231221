"""The paper's closed loop (ManipulatorPlant + ARNN / PD FMUs) against its references, and the main command."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from cosim.experiments.experiment import continuous_reference_for, cosimulation_for, record_for, reference_for, specs_for
from cosim.experiments.scenarios import ARNN_DIST, PD_DIST, SCENARIOS

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("stepper", ["python", "auto"])
@pytest.mark.parametrize("run, h, t_stop", [(ARNN_DIST, 1e-5, 0.01), (PD_DIST, 1e-4, 0.1)], ids=["arnn", "pd"])
def test_gauss_seidel_cosimulation_equals_the_monolithic_reference(paper_fmus, run, h, t_stop, stepper):
    with cosimulation_for(run, paper_fmus, stepper=stepper) as sim:
        record = record_for(sim)
        res = sim.run(h=h, t_stop=t_stop, record=record)
    ref = reference_for(run, jit=False).run(h=h, t_stop=t_stop, record=record)
    assert res.complete and len(res) == len(ref) == round(t_stop / h) + 1
    for name in record:
        scale = max(np.max(np.abs(ref[name])), 1e-300)
        assert np.max(np.abs(res[name] - ref[name])) <= 1e-12 * scale, name


def test_jacobi_differs_from_the_reference_by_order_h(paper_fmus):
    record = ["plant.q[1]", "plant.q[2]", "plant.q[3]"]
    errors = []
    with cosimulation_for(PD_DIST, paper_fmus) as sim:
        for h in (2e-4, 1e-4, 5e-5):
            jac = sim.run(h=h, t_stop=0.1, scheme="jacobi", record=record, record_every=round(1e-3 / h))
            gs = reference_for(PD_DIST, jit=False).run(h=h, t_stop=0.1, record=record, record_every=round(1e-3 / h))
            errors.append(max(np.max(np.abs(jac[n] - gs[n])) for n in record))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 1.0, atol=0.2)


def test_sampled_loop_converges_to_the_continuous_reference_at_first_order():
    """The limit h -> 0: ZOH sampling is a first-order perturbation of the continuous loop (PD: no sign terms)."""
    record = ["plant.q[1]", "plant.q[2]", "plant.q[3]"]
    cont = continuous_reference_for(PD_DIST).run(t_stop=0.1, sample=1e-3, rtol=1e-10, atol=1e-12)
    errors = []
    for h in (4e-5, 2e-5, 1e-5):
        s = reference_for(PD_DIST, jit=False).run(h=h, t_stop=0.1, record=record, record_every=round(1e-3 / h))
        errors.append(max(np.max(np.abs(s[n] - cont[n])) for n in record))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(orders, 1.0, atol=0.1)


def test_arnn_at_a_large_step_diverges_with_time_and_variable(paper_fmus, tmp_path):
    """h = 1e-4 is beyond the measured stability limit of the paper's gains (see cosim/experiments/scenarios.py)."""
    with cosimulation_for(ARNN_DIST, paper_fmus) as sim:
        res = sim.run(h=1e-4, t_stop=1.0, record=record_for(sim), bound=1e6)
    d = res.divergence
    assert res.diverged and 0 < d.time < 0.01 and d.variable
    assert f"t = {d.time:.9g} s" in d.describe() and d.variable in d.describe()
    assert len(res) >= 1 and all(np.all(np.isfinite(res[n])) for n in res.names)
    paths = res.save(tmp_path, "arnn_large_h")
    assert json.loads(paths["json"].read_text())["status"] == "diverged"


def test_run_command_writes_results_table_and_figures(paper_fmus, fmu_cache, tmp_path, capsys):
    from cosim.commands import run as run_cli

    parser = argparse.ArgumentParser()
    run_cli.configure(parser)
    args = parser.parse_args(["--scenarios", "fig5", "--t-stop", "0.02", "--out", str(tmp_path),
                              "--fmu-dir", str(fmu_cache), "--no-progress"])
    assert run_cli.main(args) == 0
    out = capsys.readouterr().out
    assert "== fig5:" in out and "ARNN without disturbance" in out and "RMS e [rad]" in out
    for key in ("arnn_dist", "arnn_nodist"):
        for suffix in (".npz", ".json", ".plant.csv", ".controller.csv", ".manifest.json"):
            assert (tmp_path / "runs" / f"{key}{suffix}").is_file()
    table = json.loads((tmp_path / "metrics.json").read_text())
    assert table[0]["scenario"] == "fig5" and len(table[0]["rows"]) == 2 * SCENARIOS["fig5"].n_joints
    figs = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert figs == [f"fig5_{k}.png" for k in ("errors", "learning", "robust", "torques", "tracking", "yhat")]


def test_unknown_scenario_is_refused(capsys, tmp_path):
    from cosim.commands import cli

    assert cli.main(["run", "--scenarios", "fig6", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "arnn-cosim run: unknown scenario 'fig6'; known: fig4, fig5, baselines, payload, mismatch, servo, matched, one_fmu"
    assert not (tmp_path / "r").exists()  # refused before anything was created


def test_specs_record_what_each_controller_has():
    assert "controller.y_hat[1]" in record_for(specs_for(ARNN_DIST))
    assert "controller.y_hat[1]" not in record_for(specs_for(PD_DIST))


def test_run_scenarios_is_the_command_as_a_function(paper_fmus, fmu_cache, tmp_path, monkeypatch):
    from cosim.experiments.experiment import run_scenarios

    monkeypatch.chdir(tmp_path)
    campaign = run_scenarios(["fig5"], out=None, fmu_dir=fmu_cache, t_stop=0.02, progress=False,
                             log=lambda *a, **k: None)
    assert set(campaign.results) == {"arnn_dist", "arnn_nodist"} and campaign.status == 0
    assert all(r.complete and r.time[-1] == pytest.approx(0.02) for r in campaign.results.values())
    rows = campaign.metrics()["fig5"]
    assert [r.run for r in rows] == ["ARNN"] * 3 + ["ARNN without disturbance"] * 3
    assert "== fig5:" in campaign.table()
    assert list(tmp_path.iterdir()) == []  # out=None writes nothing
    # A run shorter than twice the 2 s transient moves the metric window to
    # t >= t_stop / 2, so "after the transient" covers half the run, not one sample.
    assert all(r.transient == pytest.approx(0.01) for r in rows)
    res = campaign.results["arnn_dist"]
    e = np.abs(res["controller.z1[1]"][res.time >= 0.01 - 1e-12])
    assert e.size > 1 and rows[0].max_error_after == pytest.approx(e.max(), rel=0, abs=0)


def test_default_experiment_is_the_scenarios_stable_step(paper_fmus):
    """Every FMU declares the step and stop time of the paper's scenarios, at which its default
    closed loop is stable (a tool that honours the DefaultExperiment runs the paper's loop)."""
    from fmpy import read_model_description

    from cosim.experiments.scenarios import DEFAULT_H, T_STOP

    for path in paper_fmus.values():
        de = read_model_description(str(path)).defaultExperiment
        assert (float(de.stepSize), float(de.stopTime)) == (DEFAULT_H, T_STOP), path.name
    with cosimulation_for(ARNN_DIST, paper_fmus) as sim:
        res = sim.run(h=DEFAULT_H, t_stop=0.3, record=record_for(sim), record_every=100, stats_from=0.1)
    assert res.complete
    assert max(res.metadata["window"]["signals"][f"plant.tau[{i}]"]["max_abs"] for i in (1, 2, 3)) < 500.0
