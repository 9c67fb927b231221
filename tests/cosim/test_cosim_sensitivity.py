"""The sensitivity study: its plan, what a verdict depends on, the record, the command, and the main
job's claims table quoting it."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest

from cosim.experiments import readings as rd
from cosim.experiments import sensitivity as sy
from cosim.experiments import sensitivity_record as sr
from cosim.experiments.claims import RunSummary, format_claims
from cosim.experiments.metrics import JointMetrics
from cosim.studies.claims import run_sensitivity


def test_the_full_grid_runs_each_distinct_run_once():
    """384 readings; an ARNN run depends on the width, xi, its own L2 (60 or 40 of the four lambda2
    choices), the rates, the rows and the plant (2 x 3 x 2 x 2 x 2 x 2 = 96 combinations, 4 runs
    each), an RBFNN run on xi, its L2, the plant and the baseline (3 x 2 x 2 x 2 = 24, 3 runs each):
    456 runs."""
    p = sy.plan(rd.grid(), t_stop=10.0, h=1e-5, varied=list(rd.BY_NAME))
    assert len(p.selections) == 384 and len(p.runs) == 96 * 4 + 24 * 3 == 456
    by_loop = {}
    for r in p.runs:
        by_loop[r.loop.key] = by_loop.get(r.loop.key, 0) + 1
    assert by_loop == {"arnn_dist": 96, "arnn_nodist": 96, "arnn_payload": 96, "arnn_mismatch": 96,
                       "rbfnn_dist": 24, "rbfnn_payload": 24, "rbfnn_mismatch": 24}
    # the project's own selection runs exactly the main job's loops: no parameter beyond theirs
    default = p.members[0]
    from cosim.experiments.scenarios import SCENARIOS

    main = {r.key: r for name in ("fig4", "fig5", "payload", "mismatch") for r in SCENARIOS[name].runs}
    for key, i in default.items():
        mine = p.runs[i].loop.parameters()
        theirs = main[key].parameters()
        assert mine["plant"] == theirs["plant"], key
        fmu = "RBFNNController" if key.startswith("rbfnn") else "ARNNController"
        from controller.parameters import ParameterSet

        defaults = ParameterSet.default(fmu).flat()
        assert all(defaults[n] == v for n, v in mine["controller"].items()), key


def test_the_rod_reading_changes_every_run_and_its_mismatch_scales_the_inertias():
    p = sy.plan(rd.grid(["plant"]), t_stop=1.0, varied=["plant"])
    rod = p.members[1]
    mismatch = p.runs[rod["arnn_mismatch"]].loop.parameters()["plant"]
    assert mismatch["r_c[1]"] == pytest.approx(0.225)
    assert mismatch["I_c[1]"] == pytest.approx(1.3 * 4.5 * 0.45 ** 2 / 12)
    assert p.runs[rod["rbfnn_dist"]].loop.parameters()["plant"]["I_c[2]"] == pytest.approx(3.2 * 0.34 ** 2 / 12)


def test_a_bad_setting_is_refused_before_anything_runs():
    with pytest.raises(sy.SensitivityError, match="t_stop"):
        sy.plan(rd.grid(["width"]), t_stop=0.0)
    with pytest.raises(Exception, match="unknown reading 'widht'"):
        run_sensitivity(["widht"])


def _summary(rms: float, tv: float, peak: float = 20.0) -> RunSummary:
    metrics = tuple(JointMetrics("x", j, rms, rms, 2 * rms, 0.02, 1e3, peak, 10.0, tv, 2.0, 0.02, "every step",
                                 False, 10.0) for j in (1, 2, 3))
    return RunSummary(metrics, ((2.0, (rms,) * 3), (5.0, (rms,) * 3)), 10.0)


@pytest.fixture(scope="module")
def fake_study():
    """Runs whose numbers are set by construction: the RBFNN's error is 0.001 rad tuned and 0.02 rad
    held, the ARNN's 0.005 (d = 1) or 0.002 (d = 7.07); the ARNN's TV(tau)/s 80 (d = 1) or 30
    (d = 7.07) against the RBFNN's 50.  So "robust under the disturbance" holds exactly with the
    held baseline and "smoother" exactly with d = 7.07."""
    p = sy.plan(rd.grid(["width", "baseline"]), t_stop=10.0, varied=["width", "baseline"])
    outcomes = []
    for r in p.runs:
        c = dict(r.loop.controller_parameters)
        if r.loop.key.startswith("rbfnn"):
            s = _summary(0.02 if c.get("eta_W") == 0.5 else 0.001, 50.0, peak=30.0)
        else:
            wide = c.get("rbf_width", 1.0) > 2
            s = _summary(0.002 if wide else 0.005, 30.0 if wide else 80.0)
        outcomes.append(sy.RunOutcome(r.key({r.loop.plant: "p", r.loop.controller: "c"}), r.loop.key, s))
    return sy.SensitivityStudy(p, outcomes)


def test_what_a_verdict_depends_on(fake_study):
    s = fake_study
    by_sel = {sel.label: dict(zip(("converge", "faster", "smoother", "variation", "disturbance"),
                                  [c.verdict for c in claims])) for sel, claims in zip(s.plan.selections, s.claims)}
    for sel in s.plan.selections:
        v = by_sel[sel.label]
        assert v["disturbance"] == ("reproduced" if dict(sel.choices)["baseline"] == "held" else "not reproduced")
        assert v["smoother"] == ("reproduced" if dict(sel.choices)["width"] == "7.07" else "not reproduced")
    assert s.dependence("disturbance") == [("baseline", 2, 2)]
    assert s.dependence("smoother") == [("width", 2, 2)]
    assert s.dependence("converge") == []
    assert s.counts("disturbance") == {"reproduced": 2, "not reproduced": 2}
    assert s.sentence("disturbance") == "REPRODUCED under 2 of 4 readings (NOT REPRODUCED 2); depends on baseline (2 of 2)"
    assert s.sentence("converge") == "REPRODUCED under 4 of 4 readings; the same under every reading tried"
    assert s.by_choice("disturbance")["baseline"] == {"tuned": {"not reproduced": 2}, "held": {"reproduced": 2}}


def test_the_tables_fit_the_terminal_and_wide_puts_a_row_on_a_line(fake_study):
    from cosim.experiments.text import widest

    for width in (100, 80):
        assert widest(fake_study.grid(width)) <= width
        assert widest(fake_study.summary(width)) <= width
        assert widest(fake_study.values_table(width)) <= width
    wide = fake_study.grid(None).splitlines()
    assert len(wide) == 3 + 4 and "disturbance: ARNN 0.005 0.005 0.005, RBFNN [3] 0.001" in wide[3]


def test_the_main_job_says_which_readings_reproduce_a_claim_it_does_not(fake_study, tmp_path):
    """Under the project's reading, "robust under the disturbance" is not reproduced here; the
    record says baseline=held does it, and the table prints that beside the verdict."""
    record = tmp_path / "sensitivity.json"
    record.write_text(json.dumps(fake_study.to_json("test")))
    from controller.parameters import ParameterSet
    from plant.fmu_spec import parameter_values

    results = {"arnn_dist": SimpleNamespace(metadata={"parameters_in_effect": {
                   "controller": ParameterSet.default("ARNNController").flat(), "plant": parameter_values()}}),
               "rbfnn_dist": SimpleNamespace(metadata={"parameters_in_effect": {
                   "controller": ParameterSet.default("RBFNNController").flat(), "plant": parameter_values()}})}
    ctx = sr.reading_context(results, record)
    assert ctx.choices == dict(rd.DEFAULT.choices)
    assert "4 readings, t_stop = 10 s" in ctx.record
    assert ctx.notes["disturbance"].endswith("the closest readings that reproduce it change 1 reading: baseline=held")
    assert ctx.notes["converge"] == "REPRODUCED under 4 of 4 readings; the same under every reading tried"
    claims = fake_study.claims[0]
    text = format_claims(claims, 100, ctx)
    assert text.startswith("reading: d = 1, xi = 0.5, L2 = 60, rates by network, rows = centres, tip masses, RBFNN")
    assert "baseline=held" in text.split("* robust under the external disturbance: NOT REPRODUCED")[1]
    # a campaign whose reading the record does not hold says so, and claims nothing of it
    other = {k: SimpleNamespace(metadata={"parameters_in_effect": {
        **v.metadata["parameters_in_effect"],
        "controller": {**v.metadata["parameters_in_effect"]["controller"], "L2[1]": 50.0}}})
        for k, v in results.items()}
    odd = sr.reading_context(other, record)
    assert odd.notes["disturbance"].endswith("this campaign's reading is none of the record's (lambda2: another value)")
    # without a record the table says how to get one
    none = sr.reading_context(results, tmp_path / "missing.json")
    assert none.record == "" and "arnn-cosim claims" in format_claims(claims, 100, none)


@pytest.fixture(scope="module")
def study_fmus(paper_fmus):
    from cosim.experiments.experiment import model_spec
    from tests.shared_fmus import build_test_fmu

    return {**paper_fmus, "RBFNNController": build_test_fmu(model_spec("RBFNNController"))}


#: The reduced study the tests run: the baseline's two settings, 0.2 s (2 x 10 runs of 20,000 steps).
T_SHORT = 0.2


def test_the_command_runs_a_reduced_study_and_writes_its_record(study_fmus, tmp_path, monkeypatch, capsys):
    from cosim.commands.cli import main

    monkeypatch.setenv("COLUMNS", "100")
    out = tmp_path / "claims"
    args = ["claims", "--readings", "baseline", "--t-stop", str(T_SHORT), "--workers", "1", "--out", str(out),
            "--fmu-dir", str(study_fmus["ARNNController"].parent), "--no-progress"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert max(len(line) for line in printed.splitlines()) <= 100
    assert "== the paper's claims under 2 readings (baseline varied; t_stop = 0.2 s" in printed
    names = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file() and "cache" not in p.parts)
    assert names == [".arnn-cosim.journal", "figures/claims_by_reading.png", "figures/claims_metrics.png", "figures/learned_model.png",
                     "manifest.json", "sensitivity-summary.json", "sensitivity.json", "sensitivity.txt"]
    doc = json.loads((out / "sensitivity.json").read_text())
    assert [s["label"] for s in doc["selections"]] == [sel.label for sel in rd.grid(["baseline"])]
    assert doc["timing"]["runs"] == 4 + 2 * 3 and doc["timing"]["run_now"] == 10
    # the learned model of the project's reading: what the docs quote
    lm = doc["selections"][0]["learned_model"]
    assert lm["G_cap"] == 10.0 and max(lm["G_hat_max"]) <= 10.0
    # a second invocation reads every run back from the cache, and gives the same record
    assert main(args) == 0
    again = json.loads((out / "sensitivity.json").read_text())
    assert again["timing"]["cached"] == 10 and again["selections"] == doc["selections"]


def test_the_default_selection_gives_the_main_jobs_verdicts_and_values(study_fmus, tmp_path):
    """Two paths to the same runs: the study's worker and ``arnn-cosim run``'s campaign give the
    same claims, value for value (the same FMUs and parameters: bit-identical runs)."""
    from cosim.experiments.experiment import run_scenarios

    fmu_dir = study_fmus["ARNNController"].parent
    study = run_sensitivity(["baseline"], t_stop=T_SHORT, fmu_dir=fmu_dir, workers=2, log=lambda *a, **k: None)
    campaign = run_scenarios(["fig4", "fig5", "payload", "mismatch"], out=None, fmu_dir=fmu_dir, t_stop=T_SHORT,
                             figures=False, progress=False, log=lambda *a, **k: None)
    assert [c.to_json() for c in study.claims[0]] == [c.to_json() for c in campaign.claims()]
    assert study.timing["backend"] == "2 local processes"


def test_a_dask_cluster_gives_the_same_study(study_fmus):
    distributed = pytest.importorskip("distributed", reason="dask[distributed] is needed for the Dask back end")
    fmu_dir = study_fmus["ARNNController"].parent
    serial = run_sensitivity(["baseline"], t_stop=0.05, fmu_dir=fmu_dir, workers=1, log=lambda *a, **k: None)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        dask = run_sensitivity(["baseline"], t_stop=0.05, fmu_dir=fmu_dir, scheduler=cluster.scheduler_address,
                                  log=lambda *a, **k: None)
    assert dask.timing["backend"].startswith("dask")
    assert [[c.to_json() for c in cs] for cs in dask.claims] == [[c.to_json() for c in cs] for cs in serial.claims]


def test_the_command_lists_the_readings_and_refuses_bad_input(tmp_path, monkeypatch, capsys):
    from cosim.commands.cli import main

    monkeypatch.setenv("COLUMNS", "100")
    assert main(["claims", "--list"]) == 0
    listed = capsys.readouterr().out
    assert max(len(line) for line in listed.splitlines()) <= 100
    for r in rd.READINGS:
        assert f"{r.name}: {r.question}" in listed
    assert "7.07: d = 7.07; arnn.rbf_width=7.071067811865475" in listed
    with pytest.raises(SystemExit) as usage:
        main(["claims", "--readings", "widht"])
    assert usage.value.code == 2
    assert "invalid choice: 'widht'" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["claims", "--readings", "width", "--out", str(blocker / "sub")]) == 3
    assert "is a file" in capsys.readouterr().err


def test_the_paper_page_quotes_its_records():
    """docs/paper.md quotes the records under docs/_data/claims/ (written by ``arnn-cosim claims`` and
    ``arnn-cosim run``) exactly, and the claims record is of the readings the code has now."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    page = (root / "docs" / "paper.md").read_text()
    data = root / "docs" / "_data" / "claims"
    record = json.loads((data / "claims_sensitivity.json").read_text())
    assert [(r["name"], [(c["name"], c["assignments"]) for c in r["choices"]]) for r in record["readings"]] == \
        [(r.name, [(c.name, list(c.assignments)) for c in r.choices]) for r in rd.READINGS]
    assert len(record["selections"]) == len(rd.grid()) and record["settings"] == {"t_stop": 10.0, "h": 1e-05,
                                                                                     "scheme": "gauss-seidel"}
    blocks = sr.docs_tables(record, json.loads((data / "matched_metrics.json").read_text()),
                            json.loads((data / "arnn_frozen_M_metrics.json").read_text()))
    assert set(blocks) == {"claims", "choices", "single", "learned", "startup", "tv", "timing"}
    for name, text in blocks.items():
        assert text in page, f"docs/paper.md does not quote the record's {name!r}:\n{text}"
    for figure in ("claims_by_reading.png", "claims_metrics.png", "learned_model.png"):
        assert (root / "docs" / "_static" / figure).is_file() and f"_static/{figure}" in page
