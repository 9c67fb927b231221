"""Properties 1-3 and the `verify` command: verdicts and their evidence, checked independently."""

from __future__ import annotations

import argparse
import json

import casadi
import numpy as np
import pytest

import plant
from cosim.commands import verify as verify_cli
from plant.examples import example_arm
from plant.printed import printed_model
from plant.properties import property1, property2, property3, verify_properties
from plant.symbolic_model import SymbolicModel


@pytest.mark.parametrize(
    "make",
    [lambda: plant.paper_arm("tip"), lambda: plant.paper_arm("rod"),
     lambda: plant.derive_model(example_arm(2)), lambda: plant.derive_model(example_arm(6))],
    ids=["tip", "rod", "n2", "n6"],
)
def test_derived_models_property2_proven(make):
    r = property2(make(), K=200)
    assert r.verdict == "PROVEN", r.method
    assert r.counterexample is None
    assert r.max_norm_N_plus_NT < 1e-11  # and numerically at rounding level


def test_printed_model_property2_fails_with_a_checked_counterexample():
    pm = printed_model()
    r = property2(pm, K=300)
    assert r.verdict == "FAILS"
    ce = r.counterexample
    q, qd, x = (np.array(ce[k]) for k in ("q", "qd", "x"))
    # M' by central differences of the printed M along qd (no CasADi AD), C from the transcription
    e = 1e-6
    M_dot = (np.array(pm.M(q + e * qd)) - np.array(pm.M(q - e * qd))) / (2 * e)
    N = M_dot - 2 * np.array(pm.C(q, qd))
    assert x @ N @ x == pytest.approx(ce["xT_N_x"], rel=1e-6)
    assert abs(ce["xT_N_x"]) > 1.0
    S = N + N.T
    for entry in ce["N_plus_NT_nonzero"]:
        assert S[entry["row"] - 1, entry["col"] - 1] == pytest.approx(entry["value"], rel=1e-6, abs=1e-7)
    listed = {(en["row"], en["col"]) for en in ce["N_plus_NT_nonzero"]}
    for i in range(3):
        for j in range(3):
            if (i + 1, j + 1) not in listed:
                assert abs(S[i, j]) < 1e-6


def test_holds_numerically_when_zero_only_by_a_trig_identity():
    """C plus e(q) I with e = (1 - cos 2q1)/2 + cos^2 q1 - 1 == 0: true, but not a polynomial identity."""
    base = plant.paper_arm()
    q1 = base.q[0]
    e = (1 - casadi.cos(2 * q1)) / 2 + casadi.cos(q1) ** 2 - 1
    tweaked = SymbolicModel(
        "tweaked", base.q, base.qd, base.t, base.tau, base.p, base.p_names, base.p_values,
        base.M_expr, base.C_expr + e * casadi.SX.eye(3), base.G_expr, base.F_expr, base.tau_d_expr,
    )
    r = property2(tweaked, K=200)
    assert r.verdict == "HOLDS NUMERICALLY"
    assert "nonzero" in r.method
    assert property2(base, K=50, prove=False).verdict == "HOLDS NUMERICALLY"


def test_property1_derived_positive_definite_printed_not():
    r = property1(plant.paper_arm(), samples=500, seed=7)
    assert r.symmetric == "PROVEN" and r.positive_definite and 0 < r.g1 < r.g2
    # the sampled g2 cannot be far below lambda_max at the stretched arm (q2 = q3 = 0), where M is largest
    lam = np.linalg.eigvalsh(np.array(plant.paper_arm().M([0.0, 0.0, 0.0])))
    assert r.g2 >= lam[-1] - 1e-2  # q2 = q3 = 0 (stretched arm) is where M is largest
    rp = property1(printed_model(), samples=500, seed=7)
    assert not rp.positive_definite and rp.not_pd_samples > 0
    q = np.array(rp.not_pd_example_q)
    assert np.linalg.eigvalsh(np.array(printed_model().M(q)))[0] < 0


def test_property3_bounds_against_closed_forms():
    r = property3(plant.paper_arm(), samples=3000, seed=3)
    m, l, g = (4.5, 3.2, 1.6), (0.45, 0.34, 0.22), 10.0
    G1 = g * (l[0] * sum(m) + l[1] * (m[1] + m[2]) + l[2] * m[2])
    G2 = g * (l[1] * (m[1] + m[2]) + l[2] * m[2])
    G3 = g * l[2] * m[2]
    bound = np.sqrt(G1**2 + G2**2 + G3**2)  # attained at q = (pi/2, 0, 0)
    assert 0.97 * bound <= r.G_k <= bound + 1e-9
    assert r.F_k == pytest.approx(2 * np.sqrt(3), rel=1e-12)  # |F_i| = F_c = 2 whenever qd_i != 0
    # two links, rods: C qd = h sin q2 (-(2 a b + b^2), a^2) with h = m2 l1 r2, (a, b) = qd / |qd|
    r2 = property3(plant.derive_model(example_arm(2)), samples=3000, seed=3)
    h = 3.2 * 0.45 * 0.17
    phi = np.linspace(0, 2 * np.pi, 20001)
    a, b = np.cos(phi), np.sin(phi)
    sup = h * np.max(np.hypot(2 * a * b + b**2, a**2))
    assert 0.95 * sup <= r2.C_k <= sup * (1 + 1e-9)


def test_verify_properties_report_and_notes():
    rep = verify_properties(printed_model(), samples=300, K=100)
    assert rep.property2.verdict == "FAILS"
    assert any("NOT positive definite" in note for note in rep.notes)
    assert json.loads(json.dumps(rep.to_dict()))["property1"]["seed"] == 2022


def _run_cli(argv, capsys):
    parser = argparse.ArgumentParser()
    verify_cli.configure(parser)
    rc = verify_cli.main(parser.parse_args(argv))
    return rc, capsys.readouterr()


def test_verify_cli_json(capsys):
    rc, out = _run_cli(["--json", "--model", "tip", "--model", "printed", "--samples", "200", "-K", "100"], capsys)
    assert rc == 0
    data = json.loads(out.out)
    assert [d["key"] for d in data] == ["tip", "printed"]
    assert [d["property2"]["verdict"] for d in data] == ["PROVEN", "FAILS"]
    assert all(d["as_expected"] for d in data)


def test_verify_cli_table(capsys):
    rc, out = _run_cli(["--model", "rod", "--model", "printed", "--samples", "200", "-K", "100"], capsys)
    assert rc == 0
    assert "PROVEN" in out.out and "FAILS, counterexample q = (" in out.out
    assert "seed 2022, 200 samples" in out.out and "NOT positive definite" in out.out


def test_verify_cli_bad_arguments(capsys):
    # refused where the command line is parsed (status 2, argparse's one line)
    for argv, message in ((["--samples", "0"], "the number of samples must be at least 1"),
                          (["--qd-max", "nan"], "the velocity range must be a finite number > 0")):
        with pytest.raises(SystemExit) as exc:
            _run_cli(["--model", "tip", *argv], capsys)
        assert exc.value.code == 2 and message in capsys.readouterr().err


def test_any_object_with_M_C_G_functions():
    """The checks accept any model exposing casadi.Functions M, C, G (the controller's arm protocol)."""

    class Bare:
        pass

    arm = plant.paper_arm()
    bare = Bare()
    bare.M, bare.C, bare.G = arm.M.wrap(), arm.C, arm.G  # an MXFunction too
    r = verify_properties(bare, samples=200, K=100)
    assert r.property2.verdict == "PROVEN" and r.property1.positive_definite
    assert r.property3.F_k == 0.0  # no F given: zero friction
    pm = printed_model()
    bare.M, bare.C, bare.G = pm.M, pm.C, pm.G
    assert property2(bare, K=100).verdict == "FAILS"
    with pytest.raises(plant.ConfigurationError, match="casadi.Function attributes M"):
        verify_properties(object())
