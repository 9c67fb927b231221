"""Properties 1-3 of spatial arms: Property 2 proven exactly for the UR5 and the Panda, and
``arnn-cosim verify --robot / --urdf``.

The exact proof replays ``N + N^T`` (with every parameter symbolic) in a polynomial ring
(:mod:`plant.exact_algebra`); for a CRBA ``M`` whose ``M_jk`` and ``M_kj`` are one expression, the
Christoffel terms cancel pairwise, so the proof needs no trigonometric identity.  The proofs'
times are printed by ``arnn-cosim verify`` and measured in ``benchmarks/spatial_dynamics.py``.
"""

from __future__ import annotations

import argparse
import json

import casadi
import numpy as np
import pytest

import plant
from cosim.commands import verify as verify_cli
from plant.properties import property1, property2, workspace_text
from plant.spatial import derive_spatial
from urdf_samples import two_link, write

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_property2_proven_for_the_ur5_and_the_panda(name):
    model = plant.derive_model(plant.robot(name))
    r = property2(model, K=100)
    assert r.verdict == "PROVEN", r.method
    assert "symbolic parameters" in r.method and r.proof_seconds > 0
    assert r.max_norm_N_plus_NT < 1e-11


def test_property1_of_a_robot_samples_within_its_limits():
    model = plant.derive_model(plant.robot("panda"))
    p1 = property1(model, samples=300)
    assert p1.symmetric == "PROVEN" and p1.positive_definite and 0 < p1.g1 < p1.g2
    assert "joint limits" in workspace_text(model)
    assert workspace_text(plant.paper_arm()) == "q uniform in [-pi, pi]^n"


def test_a_non_christoffel_C_fails_for_a_spatial_arm():
    """The check is not vacuous for spatial arms: C' = C + S with S(q, qd) not skew fails."""
    model = plant.derive_model(plant.robot("ur5"))
    S = casadi.SX.zeros(model.n, model.n)
    S[0, 1] = model.qd[0] * casadi.sin(model.q[1])  # N + N^T gains -2 (S + S^T) != 0
    tweaked = plant.SymbolicModel("tweaked", model.q, model.qd, model.t, model.tau, model.p, model.p_names,
                                  model.p_values, model.M_expr, model.C_expr + S, model.G_expr, model.F_expr,
                                  model.tau_d_expr)
    assert property2(tweaked, K=200).verdict == "FAILS"


def _run_cli(argv, capsys):
    parser = argparse.ArgumentParser()
    verify_cli.configure(parser)
    rc = verify_cli.main(parser.parse_args(argv))
    return rc, capsys.readouterr()


def test_verify_cli_robot_and_urdf(tmp_path, capsys):
    path = write(tmp_path, two_link())
    # the UR5's proof is the test above; here the numerical part only
    rc, out = _run_cli(["--robot", "ur5", "--urdf", str(path), "--samples", "200", "-K", "50", "--json",
                        "--no-proof"], capsys)
    assert rc == 0, out.err
    data = json.loads(out.out)
    assert [d["key"] for d in data] == ["robot:ur5", f"urdf:{path}"]
    assert [d["property2"]["verdict"] for d in data] == ["HOLDS NUMERICALLY"] * 2
    assert all(d["as_expected"] for d in data) and data[0]["n"] == 6
    rc, out = _run_cli(["--urdf", str(path), "--samples", "200", "-K", "50"], capsys)
    assert rc == 0 and "PROVEN in " in out.out and "within their joint limits" in out.out


def test_verify_cli_refuses_bad_robots_and_files(tmp_path, capsys):
    rc, out = _run_cli(["--robot", "ur7", "--samples", "200"], capsys)
    assert rc == 2 and "unknown robot 'ur7'" in out.err
    rc, out = _run_cli(["--urdf", str(tmp_path / "none.urdf")], capsys)
    assert rc == 2 and "does not exist" in out.err


def test_spatial_energy_is_conserved_along_the_exact_flow():
    """dE/dt = qd . (tau - F - tau_d) along qdd of the model (Lagrangian mechanics), for any state:
    checked symbolically at random states with F = tau_d = 0 and tau = 0 (dE/dt = 0)."""
    chain = plant.robot("panda", F_c=0.0, F_v=0.0)
    model = derive_spatial(chain)
    x = casadi.vertcat(model.q, model.qd)
    E = casadi.substitute(model.energy_expr, model.p, casadi.DM(model.p_values))
    qdd = casadi.substitute(model.qdd_expr, model.p, casadi.DM(model.p_values))
    dE = casadi.Function("dE", [model.t, x, model.tau], [casadi.jtimes(E, x, casadi.vertcat(model.qd, qdd))])
    rng = np.random.default_rng(3)
    for q in chain.sample_positions(rng, 20):
        qd = rng.uniform(-2, 2, chain.n)
        scale = float(np.abs(np.array(model.G(q))).max() * np.abs(qd).max())
        # tolerance: dE/dt is a sum of terms of size |G| |qd| that cancel to 0; rounding 1e-13 of them
        assert abs(float(dE(0.0, np.concatenate([q, qd]), np.zeros(chain.n)))) < 1e-12 * max(scale, 1.0)
