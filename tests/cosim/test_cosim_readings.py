"""The readings the paper leaves open: every choice runnable, the grid, which reading a run used,
and the two controller parameters the readings need (initial weights, per-joint rates)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.parameters import ParameterSet
from cosim.experiments import readings as rd
from cosim.experiments.parameters import catalogue, parse_all, resolve
from cosim.experiments.scenarios import MISMATCH_RUNS, matched_initial_state, mismatch_parameters


def test_every_reading_names_its_choices_and_the_default_comes_first():
    for r in rd.READINGS:
        names = [c.name for c in r.choices]
        assert len(names) >= 2 and len(set(names)) == len(names), r.name
        assert r.default is r.choices[0] and r.question and r.paper
        for c in r.choices:
            assert c.evidence and c.label, (r.name, c.name)
    with pytest.raises(Exception, match="the readings: width, xi"):
        rd.reading("widht")
    with pytest.raises(Exception, match="its choices: 1, 7.07"):
        rd.reading("width").choice("7")


def test_every_choice_is_a_valid_parameter_setting_of_the_runs_it_changes():
    """Each assignment names a real parameter of the controller it targets (on the FMU the choice's
    ARNN runs use), with a value in range."""
    from cosim.experiments.sensitivity import claim_loops

    for r in rd.READINGS:
        for c in r.choices:
            sel = rd.Selection(tuple((x.name, c.name if x is r else x.default.name) for x in rd.READINGS))
            values, _ = resolve(parse_all(sel.assignments_for_runs()), claim_loops(sel.arnn_model))
            own = [a for a in sel.assignments_for_runs() if a.split(".", 1)[1] in
                   {b.split(".", 1)[1] for b in c.assignments}]
            mine, _ = resolve(parse_all(own), claim_loops(sel.arnn_model)) if own else ({}, [])
            touched = {key for key, v in mine.items() if v["controller"] or v["plant"]}
            if c.assignments:
                assert touched, (r.name, c.name)
                assert all(key.split("_")[0] in r.controllers for key in touched), (r.name, c.name, touched)
            assert values
    assert rd.reading("rates").choice("joint").arnn_model == "arnn-servo"


def test_the_defaults_are_the_fmus_own_values():
    """The project's choice of every controller reading is what the FMUs carry: no assignment of it
    changes a value (so the main job's runs are the default selection's runs)."""
    for r in rd.READINGS:
        for text in r.default.assignments:
            a = parse_all([text])[0]
            ident = "RBFNNController" if a.target == "rbfnn" else "ARNNController"
            cat = catalogue(ident)
            defaults = ParameterSet.default(ident).flat()
            for name, value in cat.expand(a).items():
                assert defaults[name] == value, (text, name)


def test_the_grid_crosses_the_varied_readings_and_keeps_the_others_at_the_default():
    full = rd.grid()
    assert len(full) == math.prod(len(r.choices) for r in rd.READINGS) == 384
    assert full[0] == rd.DEFAULT and len(set(full)) == 384
    two = rd.grid(["baseline", "width"])
    assert len(two) == 4 and two[0] == rd.DEFAULT
    for sel in two:
        assert set(sel.differs_from_default()) <= {"baseline", "width"}
    assert {tuple(sel.differs_from_default()) for sel in two} == {(), ("width",), ("baseline",), ("width", "baseline")}


def test_the_classic_width_is_b_over_root_two():
    """exp(-||x - c||^2 / b^2) = exp(-||x - c||^2 / (2 d^2)) for d = b / sqrt(2), b = 10."""
    x = np.array([0.3, -0.2, 0.9])
    assert math.exp(-np.sum(x * x) / 10.0 ** 2) == pytest.approx(math.exp(-np.sum(x * x) / (2 * rd.WIDTH_CLASSIC ** 2)),
                                                               rel=1e-15)


def test_rods_and_their_mismatch():
    rods = rd.link_model_parameters("rod")
    for k, (m, l) in enumerate(zip((4.5, 3.2, 1.6), (0.45, 0.34, 0.22)), start=1):
        assert rods[f"r_c[{k}]"] == pytest.approx(l / 2, rel=1e-15)
        assert rods[f"I_c[{k}]"] == pytest.approx(m * l * l / 12, rel=1e-15)
    heavy = mismatch_parameters(link_model="rod")
    assert heavy["m[1]"] == pytest.approx(1.3 * 4.5) and heavy["I_c[1]"] == pytest.approx(1.3 * 4.5 * 0.45 ** 2 / 12)
    # the tip arm's mismatch sets masses and friction only, as it always did
    assert set(mismatch_parameters()) == {f"{b}[{k}]" for b in ("m", "F_c") for k in (1, 2, 3)}
    assert dict(MISMATCH_RUNS[0].plant_parameters) == mismatch_parameters()


def test_matched_initial_state_is_the_reference_at_zero():
    from controller.reference import trajectory

    P = {k: ParameterSet.default("ARNNController")[k] for k in
         ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase")}
    q_d, qd_d, _ = trajectory(0.0, P)
    state = matched_initial_state()
    assert [state[f"q0[{i}]"] for i in (1, 2, 3)] == pytest.approx(q_d, abs=0)
    assert [state[f"qd0[{i}]"] for i in (1, 2, 3)] == pytest.approx(qd_d, rel=1e-15)
    assert [state[f"qd0[{i}]"] for i in (1, 2, 3)] == [1.5, 1.0, 1.5]


def _in_effect(arnn: dict | None = None, rbfnn: dict | None = None, plant: dict | None = None):
    """Parameters in effect as the master records them: the FMUs' defaults with some changed."""
    from plant.fmu_spec import parameter_values

    return {"arnn_dist": ("arnn", {"controller": {**ParameterSet.default("ARNNController").flat(), **(arnn or {})},
                                   "plant": {**parameter_values(), **(plant or {})}}),
            "rbfnn_dist": ("rbfnn", {"controller": {**ParameterSet.default("RBFNNController").flat(), **(rbfnn or {})},
                                     "plant": {**parameter_values(), **(plant or {})}})}


def test_identify_names_the_choice_of_each_reading_a_run_used():
    assert rd.identify(_in_effect()) == dict(rd.DEFAULT.choices)
    found = rd.identify(_in_effect(arnn={"rbf_width": rd.WIDTH_CLASSIC, "L2[1]": 40.0, "L2[2]": 40.0, "L2[3]": 40.0},
                                   rbfnn={"L2[1]": 40.0, "L2[2]": 40.0, "L2[3]": 40.0, "k_W": 25.0, "eta_W": 0.5},
                                   plant=rd.link_model_parameters("rod")))
    assert found == {**dict(rd.DEFAULT.choices), "width": "7.07", "lambda2": "40", "baseline": "held", "plant": "rod"}
    weights = rd.identify(_in_effect(arnn={f"W0[{l}]": v for l, v in enumerate((-1, -0.5, 0, 0.5, 1), 1)}))
    assert weights["rows"] == "weights"
    # the ARNN's gain alone is a choice of its own; a value no choice has is "other"
    odd = rd.identify(_in_effect(arnn={"xi": 2.0, "L2[1]": 40.0, "L2[2]": 40.0, "L2[3]": 40.0}))
    assert odd["lambda2"] == "40/60" and odd["xi"] == "other"
    assert rd.identify(_in_effect(rbfnn={"L2[1]": 40.0, "L2[2]": 40.0, "L2[3]": 40.0}))["lambda2"] == "60/40"
    # runs that each fit a choice but no one choice together: one plant of rods, one of tips
    rod = _in_effect(plant=rd.link_model_parameters("rod"))
    assert rd.identify({"arnn_dist": rod["arnn_dist"], "rbfnn_dist": _in_effect()["rbfnn_dist"]})["plant"] == "mixed"
    only_arnn = rd.identify({"arnn_dist": _in_effect(arnn={"xi": 2.0})["arnn_dist"]})
    assert only_arnn["xi"] == "other" and "baseline" not in only_arnn
    assert "xi: another value" in rd.describe(only_arnn)


def test_initial_weights_and_per_joint_rates_in_the_law(rng):
    """W0 sets every weight vector's start (both ARNN builds); k_joint (the servo build's) scales
    row k of every network's update, exactly, and is the numpy reference's per-row rate."""
    from controller.arnn import arnn_functions, weight_count, weight_names
    from controller.reference import arnn_reference

    w0 = (-1.0, -0.5, 0.0, 0.5, 1.0)
    nw = weight_count(3)
    for servo, ident in ((False, "ARNNController"), (True, "ARNNServoController")):
        f, ps = arnn_functions(3, 5, servo=servo), ParameterSet.default(ident)
        x0 = np.asarray(f.initial_state(ps.replace(W0=w0).vector())).ravel()
        assert np.array_equal(x0[:nw], np.tile(w0, 24))
        assert not np.asarray(f.initial_state(ps.vector())).ravel()[:nw].any()
    assert "k_joint" not in dict(ParameterSet.default("ARNNController").values)
    names = weight_names(3, 5)
    row = np.array([int(n.split("[")[1].split(",")[0]) for n in names])  # k of W_X[k, ...]
    for _ in range(5):
        t, q, qd = rng.uniform(0, 5), rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3)
        x = np.r_[rng.normal(size=nw), np.zeros(9)]  # the weights, then the (inert) command filter
        base = np.asarray(f.ode(t, x, np.r_[q, qd], ps.vector())).ravel()[:nw]
        scaled = np.asarray(f.ode(t, x, np.r_[q, qd], ps.replace(k_joint=(2.0, 0.5, 4.0)).vector())).ravel()[:nw]
        assert np.allclose(scaled, base * np.array([2.0, 0.5, 4.0])[row - 1], rtol=1e-14, atol=0)
        # the other reading of the gain table, against the numpy reference written from (38)
        joint = ps.replace(k_M=1, k_C=1, k_G=1, k_F=1, k_joint=(15, 25, 25))
        P = {d: joint[d] for d, _ in joint.values}
        ref, _ = arnn_reference(t, x, q, qd, P)
        got = np.asarray(f.ode(t, x, np.r_[q, qd], joint.vector())).ravel()
        assert np.allclose(got[:nw], ref[:nw], rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_initial_weights_reach_the_fmu(paper_fmus):
    """The FMU starts its weights at W0 (read back after initialisation), and at 0 by default."""
    from cosim.experiments.experiment import cosimulation_for
    from cosim.experiments.scenarios import ARNN_DIST

    w0 = {f"W0[{l}]": v for l, v in enumerate((-1.0, -0.5, 0.0, 0.5, 1.0), start=1)}
    for extra, want in (({}, [0.0] * 5), (w0, list(w0.values()))):
        with cosimulation_for(ARNN_DIST, paper_fmus, extra_parameters={"controller": extra}) as sim:
            res = sim.run(h=1e-5, t_stop=1e-5, record=[f"controller.W_G[2,{l}]" for l in range(1, 6)])
        assert [res[f"controller.W_G[2,{l}]"][0] for l in range(1, 6)] == want
