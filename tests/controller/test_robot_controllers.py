"""The controllers of 6- and 7-axis arms: the laws against their numpy references, the truncated
lattice, the reference inside the joint limits, and the servo design of a spatial chain.

The UR5 and the Panda come from ``example-robot-data`` (installed by ``setup.sh``).  No FMU is
built here (``test_robot_controller_fmu.py`` builds them).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.arnn import SIGNALS, arnn_functions, weight_count
from controller.backstepping import backstepping_functions
from controller.errors import DimensionError, ParameterError
from controller.parameters import ParameterSet
from controller.pd import pd_functions
from controller.rbf import lattice_gaussian_basis, lattice_nodes, lattice_size
from controller.rbfnn import rbfnn_functions
from controller.reference import (
    arnn_reference, backstepping_reference, lattice_basis, pd_reference, rbfnn_reference,
)
from controller_test_helpers import arnn_state, as_dict, assert_close, evaluate

ROBOTS = ("ur5", "panda")


@pytest.fixture(scope="module")
def chains():
    plant = pytest.importorskip("plant")
    try:
        return {name: plant.robot(name) for name in ROBOTS}
    except plant.ConfigurationError as e:  # example-robot-data missing
        pytest.skip(str(e))


@pytest.fixture(scope="module")
def scenarios(chains):
    from controller.robot_tracking import tracking_scenario

    return {name: tracking_scenario(chain) for name, chain in chains.items()}


def _model_callables(model):
    return {k: (lambda *a, _f=getattr(model, k): np.asarray(_f(*a)).reshape(_f.size_out(0))) for k in "MCGF"}


def _inputs(rng, sc):
    """A time and (q, qd) about the scenario's reference: q within 0.1 rad of q_d(t), qd of O(1) rad/s."""
    tr = sc.trajectory
    t = float(rng.uniform(0, 10))
    q_d = np.array(tr["traj_offset"]) + np.array(tr["traj_amplitude"]) * np.sin(
        np.array(tr["traj_omega"]) * t + np.array(tr["traj_phase"]))
    return t, q_d + rng.normal(0, 0.1, sc.n), rng.normal(0, 1.0, sc.n)


# --- the laws at n = 6 and 7 against their numpy references -----------------------------------

@pytest.mark.parametrize("name", ROBOTS)
def test_arnn_servo_design_of_the_arm_equals_numpy_reference(rng, scenarios, name):
    """The servo variant with the arm's design (scaled inputs, per-joint rates, techniques on)."""
    sc = scenarios[name]
    ps = sc.parameter_set("ARNNServoController")
    f = arnn_functions(sc.n, servo=True)
    nw = weight_count(sc.n)
    for _ in range(10):
        t, q, qd = _inputs(rng, sc)
        x = np.concatenate([rng.normal(0, 2.0, nw), rng.normal(0, 1.0, 3 * sc.n)])
        xdot, sig = evaluate(f, t, x, q, qd, ps)
        xdot_ref, sig_ref = arnn_reference(t, x, q, qd, as_dict(ps))
        assert_close(xdot, xdot_ref, what="state derivatives")
        for s in SIGNALS:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)


@pytest.mark.parametrize("n", [6, 7])
def test_arnn_paper_law_equals_numpy_reference(rng, n):
    f = arnn_functions(n)
    ps = ParameterSet.default("ARNNController", n)
    for _ in range(10):
        t, q, qd = float(rng.uniform(0, 10)), rng.uniform(-1.5, 1.5, n), rng.uniform(-2, 2, n)
        x = rng.normal(0, 2.0, weight_count(n))
        xdot, sig = evaluate(f, t, x, q, qd, ps)
        xdot_ref, sig_ref = arnn_reference(t, x, q, qd, as_dict(ps))
        assert_close(xdot, xdot_ref, what="weight derivatives")
        for s in SIGNALS:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)


@pytest.mark.parametrize("n", [3, 7])
def test_servo_variant_at_its_defaults_is_the_paper_law_bit_for_bit(rng, n):
    """The scaling parameters at 0, 1, 1 and k_joint = 1 change no bit: (q - 0)/1 = q, k 1 = k."""
    paper, servo = arnn_functions(n), arnn_functions(n, servo=True)
    pp, ps = ParameterSet.default("ARNNController", n), ParameterSet.default("ARNNServoController", n)
    nw = weight_count(n)
    for _ in range(10):
        t, q, qd = float(rng.uniform(0, 10)), rng.uniform(-1.5, 1.5, n), rng.uniform(-2, 2, n)
        w = rng.normal(0, 2.0, nw)
        xdot_p, sig_p = evaluate(paper, t, w, q, qd, pp)
        xdot_s, sig_s = evaluate(servo, t, arnn_state(w, ps), q, qd, ps)
        assert np.array_equal(xdot_p, xdot_s[:nw])
        for s in SIGNALS:
            assert np.array_equal(sig_p[s.name], sig_s[s.name]), s.name


def test_network_inputs_are_scaled_and_rows_adapt_at_their_own_rate(rng):
    """Moving the offset by c rho and the range by 2 is the same law at q shifted and stretched;
    k_joint multiplies exactly the rows of its joint."""
    n = 6
    f = arnn_functions(n, servo=True)
    base = ParameterSet.default("ARNNServoController", n).replace(eta_M=0.3, eta_G=0.2)
    nw = weight_count(n)
    t, q, qd = 0.7, rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    x = arnn_state(rng.normal(0, 1, nw), base)
    o, rho, rho_d = rng.uniform(-1, 1, n), rng.uniform(0.5, 2, n), rng.uniform(0.5, 2, n)
    scaled = base.replace(rbf_q_offset=o, rbf_q_range=rho, rbf_qd_range=rho_d)
    _, sig_s = evaluate(f, t, x, q, qd, scaled)
    # the scaled network at (q, qd) sees what the unscaled one sees at ((q - o)/rho, qd/rho_d); compare
    # the network output on W_G alone (the other terms use q itself through z1, z2)
    only_G = np.zeros_like(x)
    only_G[2 * n * n * 5:2 * n * n * 5 + n * 5] = x[2 * n * n * 5:2 * n * n * 5 + n * 5]
    only_G[nw:] = x[nw:]
    from controller.reference import basis

    Xi = basis((q - o) / rho, np.linspace(-1, 1, 5), 1.0)
    _, sig_g = evaluate(f, t, only_G, q, qd, scaled)
    assert_close(sig_g["y_hat"], only_G[2 * n * n * 5:2 * n * n * 5 + n * 5].reshape(n, 5) @ Xi,
                 what="G network on the scaled input")
    assert sig_s["tau"].shape == (n,)
    kappa = rng.uniform(0.1, 3.0, n)
    xdot_1, _ = evaluate(f, t, x, q, qd, base)
    xdot_k, _ = evaluate(f, t, x, q, qd, base.replace(k_joint=kappa))
    rows = np.concatenate([np.repeat(np.arange(n), n * 5), np.repeat(np.arange(n), n * 5),
                           np.repeat(np.arange(n), 5), np.repeat(np.arange(n), 5)])
    assert_close(xdot_k[:nw], kappa[rows] * xdot_1[:nw], what="row k scaled by kappa_k")
    assert np.array_equal(xdot_k[nw:], xdot_1[nw:])


def test_state_time_shift_delays_the_states_reference_only(rng):
    """x'(t) with the shift delta is x'(t - delta) without it, bit for bit; the outputs stay at t."""
    n = 6
    f = arnn_functions(n, servo=True)
    base = ParameterSet.default("ARNNServoController", n).replace(saturation=1.0, tau_max=30.0)
    shifted = base.replace(state_time_shift=0.37e-3)
    for _ in range(5):
        t, q, qd = float(rng.uniform(0, 10)), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        x = np.concatenate([rng.normal(0, 1, weight_count(n)), rng.normal(0, 1, 3 * n)])
        xdot_s, sig_s = evaluate(f, t, x, q, qd, shifted)
        xdot_0, _ = evaluate(f, t - 0.37e-3, x, q, qd, base)
        _, sig_0 = evaluate(f, t, x, q, qd, base)
        assert np.array_equal(xdot_s, xdot_0)
        for s in SIGNALS:
            assert np.array_equal(sig_s[s.name], sig_0[s.name]), s.name


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("identifier", ["PDServoController", "BacksteppingServoController"])
def test_baselines_of_the_arm_equal_numpy_references(rng, scenarios, name, identifier):
    sc = scenarios[name]
    ps = sc.parameter_set(identifier)
    if identifier == "PDServoController":
        f, ref = pd_functions(sc.n, servo=True), pd_reference
    else:
        f = backstepping_functions(sc.model, servo=True)
        model = _model_callables(sc.model)
        ref = lambda t, x, q, qd, P: backstepping_reference(t, x, q, qd, P, model)  # noqa: E731
    clipped = 0
    for _ in range(20):
        t, q, qd = _inputs(rng, sc)
        _, sig = evaluate(f, t, np.zeros(0), q, qd, ps)
        _, sig_ref = ref(t, np.zeros(0), q, qd, as_dict(ps))
        for s in f.signals:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)
        assert np.all(np.abs(sig["tau"]) <= np.asarray(sc.tau_max))
        clipped += int(np.sum(np.abs(sig["tau"]) == np.asarray(sc.tau_max)))
    assert clipped > 0, "inputs 0.1 rad off the reference should reach some limit: the test would be weak"


def test_backstepping_of_a_chain_is_built_from_its_derived_model(rng, chains):
    """backstepping_functions(chain) derives the chain itself: the same law as from its model."""
    import plant

    chain = chains["ur5"]
    f_chain, f_model = backstepping_functions(chain), backstepping_functions(plant.derive_model(chain))
    ps = ParameterSet.default("BacksteppingController", 6, 1)
    t, q, qd = 1.3, rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    a, b = evaluate(f_chain, t, np.zeros(0), q, qd, ps)[1], evaluate(f_model, t, np.zeros(0), q, qd, ps)[1]
    assert np.array_equal(a["tau"], b["tau"])


# --- the RBFNN's truncated lattice ----------------------------------------------------------

@pytest.mark.parametrize("k, p, r, count", [(3, 5, 2, 61), (6, 5, 2, 265), (7, 5, 2, 365), (7, 5, 1, 29),
                                            (7, 5, 3, 2605), (3, 5, 3, 125), (4, 3, None, 81)])
def test_truncated_lattice_sizes(k, p, r, count):
    nodes = lattice_nodes(k, p, r)
    assert lattice_size(k, p, r) == len(nodes) == len(set(nodes)) == count
    assert all(sum(j != (p - 1) // 2 for j in idx) <= (k if r is None else r) for idx in nodes)
    assert nodes == sorted(nodes), "lattice order: the first coordinate slowest"


def test_truncated_lattice_is_the_full_lattice_restricted_bit_for_bit(rng):
    """Each kept node is the full lattice's node, bit for bit (same products, same order), and
    order >= k is the full lattice itself."""
    import casadi

    k, p = 4, 5
    s = casadi.SX.sym("s", k)
    levels = casadi.DM(np.linspace(-1, 1, p))
    f = {r: casadi.Function("xi", [s], [lattice_gaussian_basis(s, levels, 0.5, r)]) for r in (None, 2, 4, 9)}
    full_index = {idx: i for i, idx in enumerate(lattice_nodes(k, p))}
    keep = [full_index[idx] for idx in lattice_nodes(k, p, 2)]
    for _ in range(20):
        x = rng.uniform(-1.2, 1.2, k)
        full = np.asarray(f[None](x)).ravel()
        assert np.array_equal(np.asarray(f[2](x)).ravel(), full[keep])
        assert np.array_equal(np.asarray(f[4](x)).ravel(), full) and np.array_equal(np.asarray(f[9](x)).ravel(), full)
        # and the explicit centres of the numpy reference
        np.testing.assert_allclose(np.asarray(f[2](x)).ravel(), lattice_basis(x, np.linspace(-1, 1, p), 0.5, 2),
                                   rtol=1e-14, atol=0)


@pytest.mark.parametrize("n", [6, 7])
def test_rbfnn_beyond_five_joints_equals_numpy_reference(rng, n):
    f = rbfnn_functions(n)
    assert len(f.states) == n * lattice_size(n, 5, 2)
    ps = ParameterSet.default("RBFNNController", n).replace(rbf_q_offset=0.1, rbf_q_range=0.8)
    for _ in range(5):
        t, q, qd = float(rng.uniform(0, 10)), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        x = rng.normal(0, 3, len(f.states))
        xdot, sig = evaluate(f, t, x, q, qd, ps)
        xdot_ref, sig_ref = rbfnn_reference(t, x, q, qd, as_dict(ps), order=2)
        assert_close(xdot, xdot_ref, what="RBFNN weight derivatives")
        for s in f.signals:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)


def test_the_paper_rbfnn_keeps_its_full_lattice():
    assert len(rbfnn_functions(3).states) == 3 * 125
    assert len(rbfnn_functions(5, 5).states) == 5 * 5**5  # the largest full lattice of the default


# --- the reference inside the joint limits ----------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
def test_reference_stays_inside_the_limits_and_starts_at_rest(chains, name):
    from controller.trajectory import start_position, within_limits

    chain = chains[name]
    tr = within_limits(chain, 0.2, 0.5)
    o, a, w, ph = (np.array(tr[k]) for k in ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase"))
    lo, hi = chain.position_limits
    np.testing.assert_allclose(o, 0.5 * (lo + hi), rtol=0, atol=1e-15)
    np.testing.assert_allclose(a, 0.1 * (hi - lo), rtol=1e-15)
    t = np.linspace(0, 60, 60001)[:, None]
    q_d, qd_d = o + a * np.sin(w * t + ph), a * w * np.cos(w * t + ph)
    assert np.all(q_d >= lo + 0.8 * 0.5 * (hi - lo) - 1e-12) and np.all(q_d <= hi - 0.8 * 0.5 * (hi - lo) + 1e-12)
    assert np.all(np.abs(qd_d) <= 0.5 * chain.velocity_limits * (1 + 1e-12))
    np.testing.assert_allclose(start_position(tr), o - a, rtol=0, atol=1e-15)
    np.testing.assert_allclose(qd_d[0], 0.0, atol=1e-15)  # at rest at t = 0
    paper_omega = np.array([1.5, 2.0, 1.5] * 3)[:chain.n]
    assert np.all(w <= paper_omega) and np.any(w == paper_omega) or name == "ur5"


def test_reference_refuses_bad_fractions(chains):
    from controller.trajectory import within_limits

    with pytest.raises(ParameterError, match="fraction"):
        within_limits(chains["ur5"], 1.0)
    with pytest.raises(ParameterError, match="speed_fraction"):
        within_limits(chains["ur5"], 0.2, 0.0)


# --- the servo design of a spatial chain ------------------------------------------------------

def _fresh_mass_matrices(sc, count=None, seed=123):
    """M(q) at fresh samples of the design's position box (not the design's own samples; as many,
    ``4000 n``, unless ``count`` says)."""
    count = count or 4000 * sc.n
    tr = sc.trajectory
    o, a = np.array(tr["traj_offset"]), np.abs(np.array(tr["traj_amplitude"])) + 0.2
    lo, hi = sc.chain.position_limits
    rng = np.random.default_rng(seed)
    qs = np.clip(o + rng.uniform(-1, 1, (count, sc.n)) * a, lo, hi)
    M = np.asarray(sc.model.M.map(count)(qs.T), float).reshape(sc.n, count, sc.n).transpose(1, 0, 2)
    return 0.5 * (M + M.transpose(0, 2, 1))


@pytest.mark.parametrize("name", ROBOTS)
def test_servo_design_puts_each_loops_sampled_limit_at_margin_times_h(scenarios, name):
    """The joint-scaled design: with K_d = diag(L2) (PD) or diag(L2) + M L1 (the backstepping, and
    the ARNN without command filter once Mhat = M), the Jury bound h < 2 / lambda_max(M^-1 K_d)
    is margin * h at the worst sampled pose.

    The design takes its bound from its own 4000 n samples; these are as many others, so the worst
    pose differs: the eigenvalue bound the design uses is within 2.5 % of its value over 32,000 n
    samples (measured, controller.servo.workspace_bounds), hence the 3 % tolerance."""
    from controller.servo import DEFAULT_MARGIN

    sc = scenarios[name]
    M = _fresh_mass_matrices(sc)
    Minv = np.linalg.inv(M)
    for controller, extra in (("PDServoController", 0.0), ("ARNNServoController", 1.0),
                              ("BacksteppingServoController", 1.0)):
        d = sc.designs[controller]
        K = np.diag(d["L2"])[None] + extra * d["L1"] * M
        lam = np.max(np.linalg.eigvals(Minv @ K).real)
        assert 2.0 / lam == pytest.approx(DEFAULT_MARGIN * sc.h, rel=0.03), controller
        assert d["tau_max"] == sc.chain.tau_max and d["saturation"] == 1.0
    arnn = sc.designs["ARNNServoController"]
    np.testing.assert_allclose(np.array(arnn["L2"]) / max(arnn["L2"]), arnn["k_joint"], rtol=1e-12)
    assert max(arnn["k_joint"]) == 1.0 and min(arnn["k_joint"]) > 0.0
    assert arnn["rbf_width"] == pytest.approx(math.sqrt(sc.n / 3.0))
    assert arnn["command_filter"] == 0.0 and arnn["state_time_shift"] == 0.5 * sc.h


@pytest.mark.parametrize("name", ROBOTS)
def test_joint_scale_is_the_smallest_effective_inertia(scenarios, name):
    """D_k = min over the box of 1/(M^-1)_kk, relative to the largest: recomputed on as many fresh samples.

    A minimum over 4000 n random points of a 7-D box depends on the points: measured over seeds
    and up to 16,000 n points, the Panda's D_5 (whose minimum lies in a small corner region)
    moves by up to 5 % and the largest, D_2, by 1.5 %; the others by less than 2 %.  Hence 6 %."""
    sc = scenarios[name]
    D = (1.0 / np.einsum("nkk->nk", np.linalg.inv(_fresh_mass_matrices(sc, seed=7)))).min(axis=0)
    np.testing.assert_allclose(sc.designs["ARNNServoController"]["k_joint"], D / D.max(), rtol=0.06)


def test_uniform_design_of_the_paper_arm_is_unchanged():
    """Without joint scaling a chain-free call is the paper arm's design (one L2 for every joint)."""
    from controller.servo import servo_parameters

    d = servo_parameters(1e-3)
    assert isinstance(d["L2"], float) and "k_joint" not in d and "rbf_q_range" not in d
    assert d["tau_max"] == (150.0, 60.0, 20.0)


def test_servo_design_refuses_a_wrong_joint_count_and_missing_limits(chains):
    import plant

    from controller.servo import servo_parameters

    with pytest.raises(ParameterError, match="n = 3 joints, but the arm"):
        servo_parameters(1e-3, arm=chains["ur5"], n=3)
    free = chains["ur5"].with_values(joints=[j.__class__(**{**j.__dict__, "effort": math.inf})
                                            for j in chains["ur5"].joints])
    with pytest.raises(ParameterError, match="no torque limits"):
        servo_parameters(1e-3, arm=plant.derive_model(free))
    with pytest.raises(ParameterError, match="unknown entries"):
        servo_parameters(1e-3, arm=chains["ur5"], trajectory={"traj_speed": 1.0})


# --- the scenario -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ROBOTS)
def test_tracking_scenario_starts_on_the_reference_with_the_payload_event(scenarios, name):
    from controller.robot_tracking import PAYLOAD, PAYLOAD_TIME

    sc = scenarios[name]
    from controller.trajectory import start_position

    q0 = start_position(sc.trajectory)
    assert sc.chain.q0 == q0 and sc.chain.qd0 == (0.0,) * sc.n
    assert [sc.plant_parameters[f"q0[{k}]"] for k in range(1, sc.n + 1)] == list(q0)
    assert sc.payload_event == (PAYLOAD_TIME, "plant", "payload", PAYLOAD)
    assert sc.h == 1e-3 and sc.t_stop == 10.0
    for c, values in sc.controllers.items():
        ps = sc.parameter_set(c)
        assert ps.flat() == dict(values)
        assert tuple(ps["traj_offset"]) == sc.trajectory["traj_offset"]
        assert tuple(ps["tau_max"]) == sc.chain.tau_max


def test_tracking_scenario_refuses_what_it_cannot_design(chains):
    from controller.robot_tracking import tracking_scenario

    with pytest.raises(ParameterError, match="payload"):
        tracking_scenario(chains["ur5"], payload_time=12.0)
    with pytest.raises(ParameterError, match="no design for"):
        tracking_scenario(chains["ur5"], controllers=("RBFNNController",))
    with pytest.raises(ParameterError, match="SerialChain"):
        tracking_scenario(3)


def test_controller_specs_take_the_arm(chains):
    from controller.fmu_spec import arnn_spec, controller_spec, pd_spec, rbfnn_spec

    panda = chains["panda"]
    assert len(arnn_spec(arm=panda, servo=True).states) == weight_count(7) + 21
    assert "panda (7 joints)" in arnn_spec(arm=panda).description
    assert len(pd_spec(arm=panda).inputs) == 14
    assert len(rbfnn_spec(arm=panda).states) == 7 * 365
    assert controller_spec("BacksteppingServoController", arm=panda).model_identifier == "BacksteppingServoController"
    with pytest.raises(DimensionError, match="n = 6 joints, but the arm 'panda' has 7"):
        arnn_spec(6, arm=panda)
