"""The servo-rate techniques of the ARNN law: off means the paper's law bit for bit, on means their equations.

The paper-law values come from the code of commit 5d66484 (before these parameters
existed), computed by ``tests/controller/data/make_paper_law_reference.py`` and
stored in ``data/paper_law_5d66484.npz``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controller.arnn import SIGNALS, arnn_functions, weight_count
from controller.errors import ParameterError
from controller.parameters import ParameterSet, parameter_values
from controller.reference import arnn_reference, backstepping_reference, pd_reference
from controller.techniques import command_filter_rhs
from controller_test_helpers import arnn_state, as_dict, assert_close, evaluate, random_inputs

ID = "ARNNServoController"  # the servo-rate techniques are compiled in only here
DATA = Path(__file__).resolve().parent / "data"

#: Every servo parameter changed from its default, with the switches left off.
INERT = dict(filter_omega=37.0, filter_zeta=0.3, W_max_M=1e-3, W_max_C=1e-3, W_max_G=1e-3,
             W_max_F=1e-3, projection_tolerance=0.5, tau_max=(1e-3, 2e-3, 3e-3))
ON = dict(command_filter=1.0, filter_omega=150.0, filter_zeta=0.8, projection=1.0, W_max_M=0.8,
          W_max_C=0.9, W_max_G=2.0, W_max_F=1.5, projection_tolerance=0.2, saturation=1.0,
          tau_max=(30.0, 12.0, 4.0), boundary_layer=0.05)


@pytest.fixture(scope="module")
def functions():
    return arnn_functions(3, servo=True)


# --- the paper's law, bit for bit ------------------------------------------------------------

@pytest.fixture(scope="module")
def paper_law():
    sys.path.insert(0, str(DATA))
    try:
        import make_paper_law_reference as gen
    finally:
        sys.path.remove(str(DATA))
    stored = np.load(DATA / "paper_law_5d66484.npz")
    assert bool(stored["source_is_tree"]), "the stored values were not computed from the old tree"
    return stored, gen.compute(lambda n_x: weight_count(3))


@pytest.mark.parametrize("controller", ["ARNNController", "PDController", "BacksteppingController"])
@pytest.mark.parametrize("what", ["y", "xdot", "loop"])
def test_defaults_reproduce_commit_5d66484(paper_law, controller, what):
    """Seeded random inputs (outputs, weight derivatives) bit for bit, and a 30 ms closed loop at
    h = 1e-5 s to round-off.

    The loop runs against this tree's plant, whose forward dynamics are now evaluated in the
    absolute-angle form (:mod:`plant.absolute_dynamics`), equal to the old Christoffel form to
    round-off, not bit for bit; so the loop's rows must agree to 1e-9 of each signal's largest
    magnitude (as ``tests/fmu_src/test_runtime_scenarios.py`` asks of the 10 s runs), while the
    controller's own values, ``y`` and ``xdot``, must be identical.
    """
    stored, now = paper_law
    key = f"{controller}/{what}"
    assert now[key].shape == stored[key].shape
    if what == "loop":
        scale = np.max(np.abs(stored[key]), axis=1, keepdims=True)
        err = np.abs(now[key] - stored[key])
        assert np.all(err <= 1e-9 * scale), f"{key}: max relative difference {np.max(err / scale):.3g}"
        return
    assert np.array_equal(now[key], stored[key]), (
        f"{key}: max difference {np.max(np.abs(now[key] - stored[key])):.3g}")


def test_the_servo_variant_switched_off_is_the_paper_fmu(functions, rng):
    """ARNNServoController with every switch off gives ARNNController's outputs and weight
    derivatives bit for bit: compiling the techniques out changes no value, only the cost."""
    paper_fun = arnn_functions(3)
    paper, servo = ParameterSet.default("ARNNController"), ParameterSet.default(ID).replace(**INERT)
    assert len(paper_fun.states) == 120 and len(functions.states) == 129
    for _ in range(20):
        t, q, qd = random_inputs(rng, 3)
        w = rng.normal(0.0, 2.0, 120)
        xdot_p, sig_p = evaluate(paper_fun, t, w, q, qd, paper)
        xdot_s, sig_s = evaluate(functions, t, arnn_state(w, ParameterSet.default(ID)), q, qd, servo)
        assert np.array_equal(xdot_p, xdot_s[:120])
        for sname in sig_p:
            assert np.array_equal(sig_p[sname], sig_s[sname]), sname


def test_switched_off_techniques_contribute_nothing(functions, rng):
    """Switches at 0, every other servo parameter moved, the filter states anywhere: the paper's values."""
    paper = ParameterSet.default(ID)
    moved = paper.replace(**INERT)
    for _ in range(20):
        t, q, qd = random_inputs(rng, 3)
        x = np.concatenate([rng.normal(0.0, 2.0, 120), rng.normal(0.0, 5.0, 9)])
        xdot_p, sig_p = evaluate(functions, t, x, q, qd, paper)
        xdot_m, sig_m = evaluate(functions, t, x, q, qd, moved)
        assert np.array_equal(xdot_p, xdot_m)
        for s in SIGNALS:
            assert np.array_equal(sig_p[s.name], sig_m[s.name]), s.name
        assert np.all(xdot_p[120:] == 0.0), "the filter states must be inert with command_filter = 0"
        x_start = arnn_state(x[:120], paper)
        xdot_s, sig_s = evaluate(functions, t, x_start, q, qd, paper)
        assert np.array_equal(xdot_s[:120], xdot_p[:120]) and np.array_equal(sig_s["tau"], sig_p["tau"])


@pytest.mark.parametrize("switch", ["command_filter", "projection", "saturation"])
def test_each_switch_alone_changes_the_law(functions, rng, switch):
    """A switch that could never change anything would make the test above empty."""
    paper = ParameterSet.default(ID).replace(**INERT)
    on = paper.replace(**{switch: 1.0})
    changed = False
    for _ in range(20):
        t, q, qd = random_inputs(rng, 3)
        x = np.concatenate([rng.normal(0.0, 2.0, 120), rng.normal(0.0, 5.0, 9)])
        xdot_p, sig_p = evaluate(functions, t, x, q, qd, paper)
        xdot_o, sig_o = evaluate(functions, t, x, q, qd, on)
        changed |= not (np.array_equal(xdot_p, xdot_o) and np.array_equal(sig_p["tau"], sig_o["tau"]))
    assert changed


# --- the techniques on, against the numpy reference -------------------------------------------

@pytest.mark.parametrize("variant", [
    dict(command_filter=1.0), dict(projection=1.0, W_max_M=0.8, W_max_C=0.9, W_max_G=2.0, W_max_F=1.5),
    dict(saturation=1.0, tau_max=(30.0, 12.0, 4.0)), ON, {**ON, "eta_M": 0.0, "eta_G": 0.0}])
def test_techniques_equal_numpy_reference(functions, rng, variant):
    ps = ParameterSet.default(ID).replace(**variant)
    P = as_dict(ps)
    for _ in range(20):
        t, q, qd = random_inputs(rng, 3)
        x = np.concatenate([rng.normal(0.0, 1.0, 120), rng.normal(0.0, 3.0, 9)])
        xdot, sig = evaluate(functions, t, x, q, qd, ps)
        xdot_ref, sig_ref = arnn_reference(t, x, q, qd, P)
        assert_close(xdot, xdot_ref, what="state derivatives")
        for s in SIGNALS:
            assert_close(sig[s.name], sig_ref[s.name], what=s.name)


def test_command_filter_replaces_alpha1_by_its_states(functions, rng):
    """With the filter on: z2 = alpha1_c - qd, y_hat uses alpha1_c' and alpha1_c, tau couples v1 = z1 - chi1."""
    ps = ParameterSet.default(ID).replace(command_filter=1.0, xi=0.0, eta_P=0.0)
    t, q, qd = random_inputs(rng, 3)
    x = np.zeros(129)
    x[120:] = rng.normal(0.0, 2.0, 9)
    a_c, a_c_dot, chi1 = x[120:123], x[123:126], x[126:129]
    _, sig = evaluate(functions, t, x, q, qd, ps)
    assert_close(sig["z2"], a_c - qd, what="z2_c")
    assert_close(sig["tau"], ps["L2"] * (a_c - qd) + sig["z1"] - chi1, what="tau with zero weights")
    W = np.zeros(120)
    W[0] = 1.0  # W_M[1,1,1]: Mhat_11 = Xi_M,1(q)
    xdot, sig = evaluate(functions, t, np.concatenate([W, x[120:]]), q, qd, ps)
    Xi1 = math.exp(-np.sum((q + 1.0) ** 2) / 2.0)
    assert_close(sig["y_hat"], [Xi1 * a_c_dot[0], 0.0, 0.0], what="y_hat = Mhat alpha1_c'")


def test_command_filter_tracks_a_smooth_signal_at_its_bandwidth():
    """Steady state on sinusoids: the filter's frequency response; step: the error's decay rate."""
    L1, omega, zeta = np.full(1, 80.0), 200.0, 0.7
    for w in (5.0, 50.0, 200.0, 600.0):
        def rhs(t, s):
            a1 = np.array([math.sin(w * t)])
            d = command_filter_rhs(s[0:1], s[1:2], s[2:3], a1, L1, omega, zeta)  # plain arithmetic: numpy works
            return np.concatenate([np.asarray(v, float).ravel() for v in d])
        T = 30.0 / (zeta * omega) + 4 * 2 * math.pi / w
        sol = solve_ivp(rhs, (0, T), np.zeros(3), rtol=1e-10, atol=1e-12, dense_output=True,
                        max_step=0.05 / max(w, omega))
        tt = np.linspace(T - 2 * 2 * math.pi / w, T, 2001)
        out, out_dot = sol.sol(tt)[0], sol.sol(tt)[1]
        H = omega**2 / (omega**2 - w**2 + 2j * zeta * omega * w)
        expected = np.abs(H) * np.sin(w * tt + np.angle(H))
        assert np.max(np.abs(out - expected)) < 1e-6, f"w = {w}"
        # alpha1_c' is the filtered derivative: H(jw) applied to alpha1' = w cos(w t)
        assert np.max(np.abs(out_dot - np.abs(H) * w * np.cos(w * tt + np.angle(H)))) < 1e-6 * max(w, 1.0)
        if w <= 5.0:  # well inside the bandwidth: |alpha1_c' - alpha1'| <= |1 - H| |alpha1'|
            assert np.max(np.abs(out_dot - w * np.cos(w * tt))) <= abs(1 - H) * w * (1 + 1e-6)
            assert abs(1 - H) < 2 * zeta * w / omega + (w / omega) ** 2
    # step response of the error, zeta = 1: e(t) = -(1 + omega t) exp(-omega t)
    def rhs_step(t, s):
        d = command_filter_rhs(s[0:1], s[1:2], s[2:3], np.ones(1), L1, omega, 1.0)
        return np.concatenate([np.asarray(v, float).ravel() for v in d])
    tt = np.linspace(0.0, 0.06, 61)
    sol = solve_ivp(rhs_step, (0, 0.06), np.zeros(3), t_eval=tt, rtol=1e-11, atol=1e-13)
    err = sol.y[0] - 1.0
    np.testing.assert_allclose(err, -(1 + omega * tt) * np.exp(-omega * tt), atol=1e-8)
    rate = -np.polyfit(tt[20:], np.log(np.abs(err[20:]) / (1 + omega * tt[20:])), 1)[0]
    assert rate == pytest.approx(omega, rel=1e-4)


def test_compensated_error_obeys_the_filter_free_dynamics(functions):
    """v1' = -L1 v1 + z2_c exactly (Farrell et al. 2009), whatever the filter error."""
    ps = ParameterSet.default(ID).replace(command_filter=1.0)
    rng = np.random.default_rng(3)
    for _ in range(10):
        t, q, qd = random_inputs(rng, 3)
        x = np.concatenate([np.zeros(120), rng.normal(0.0, 3.0, 9)])
        xdot, sig = evaluate(functions, t, x, q, qd, ps)
        chi1, d_chi1 = x[126:129], xdot[126:129]
        z1_dot = np.array([1.5 * math.cos(1.5 * t), math.cos(2 * t), 1.5 * math.cos(1.5 * t)]) - qd
        v1, v1_dot = sig["z1"] - chi1, z1_dot - d_chi1
        assert_close(v1_dot, -ps["L1"] * v1 + sig["z2"], what="v1'")


# --- projection -------------------------------------------------------------------------------

def test_projection_keeps_every_weight_vector_in_its_ball(functions):
    """Smooth inputs that drive the weights far out (x30 and more unprojected): ||W|| <= W_max.

    The ball is invariant in continuous time; held-input RK4 at step ``dt`` can end a
    step outside by its local error, so the excess is checked to vanish as ``dt``
    shrinks (at ``dt = 1e-3`` these deliberately fast updates, ``dt ||W'|| ~ W_max``,
    overshoot by about 5 %; at ``2.5e-4`` by 1.5e-5).
    """
    bounds = dict(W_max_M=0.05, W_max_C=0.2, W_max_G=2.0, W_max_F=1.0)
    base = ParameterSet.default(ID).replace(eta_M=0, eta_C=0, eta_G=0, eta_F=0, k_M=0.01, k_C=5.0,
                                            k_G=45.0, k_F=45.0, **bounds)
    W_max = np.repeat([0.05, 0.2, 2.0, 1.0], [9, 9, 3, 3])
    f_ode = functions.ode

    def peak_ratio(projected: float, dt: float, t_end: float = 0.5) -> float:
        ps = base.replace(projection=projected)
        p = ps.vector()
        x = arnn_state(np.zeros(120), ps)
        peak = np.zeros(24)
        for k in range(round(t_end / dt)):
            t = k * dt
            q = np.array([math.sin(1.5 * t), 0.5 * math.sin(2 * t), math.sin(1.5 * t)]) + 0.1 * np.sin(
                np.array([7.0, 11.0, 13.0]) * t)
            u = np.r_[q, 2 * np.cos(np.array([3.0, 5.0, 17.0]) * t)]  # held over the step
            f = lambda tt, xx: f_ode(tt, xx, u, p).full().ravel()  # noqa: E731
            k1 = f(t, x)
            k2 = f(t + dt / 2, x + dt / 2 * k1)
            k3 = f(t + dt / 2, x + dt / 2 * k2)
            k4 = f(t + dt, x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            peak = np.maximum(peak, np.linalg.norm(x[:120].reshape(24, 5), axis=1))
        return float(np.max(peak / W_max))

    assert peak_ratio(0.0, 1e-3) > 30.0, "the inputs must push the unprojected weights far out"
    coarse, fine = peak_ratio(1.0, 2.5e-4) - 1.0, peak_ratio(1.0, 1.25e-4) - 1.0
    assert coarse < 1e-4 and fine < coarse / 4, (coarse, fine)


def test_projection_is_the_identity_inside_and_radially_zero_on_the_boundary():
    import casadi

    from controller.techniques import smooth_projection

    W, y = casadi.SX.sym("W", 4), casadi.SX.sym("y", 4)
    f = casadi.Function("proj", [W, y], [smooth_projection(W, y, 2.0, 0.2)])
    rng = np.random.default_rng(5)
    for _ in range(50):
        d = rng.normal(size=4)
        u = rng.normal(size=4)
        u /= np.linalg.norm(u)
        inside = u * 2.0 / math.sqrt(1.2) * rng.uniform(0, 1)
        np.testing.assert_array_equal(np.asarray(f(inside, d)).ravel(), d)
        out = np.asarray(f(2.0 * u, d)).ravel()
        if u @ d > 0:
            assert abs(u @ out) < 1e-12
        else:
            np.testing.assert_array_equal(out, d)


# --- saturation -------------------------------------------------------------------------------

def test_saturation_clips_and_stops_learning_on_saturated_joints(functions, rng):
    ps = ParameterSet.default(ID).replace(saturation=1.0, tau_max=(5.0, 2.0, 1.0))
    free_ps = ParameterSet.default(ID)
    hit = 0
    for _ in range(30):
        t, q, qd = random_inputs(rng, 3)
        x = arnn_state(rng.normal(0.0, 1.0, 120), ps)
        xdot, sig = evaluate(functions, t, x, q, qd, ps)
        xdot_free, sig_free = evaluate(functions, t, x, q, qd, free_ps)
        assert np.all(np.abs(sig["tau"]) <= ps["tau_max"])
        np.testing.assert_array_equal(sig["tau"], np.clip(sig_free["tau"], -ps["tau_max"], ps["tau_max"]))
        W = x[:120]
        for k in range(3):
            saturated = abs(sig_free["tau"][k]) > ps["tau_max"][k]
            hit += saturated
            rows = np.r_[np.arange(k * 15, k * 15 + 15), 45 + np.arange(k * 15, k * 15 + 15),
                         90 + np.arange(k * 5, k * 5 + 5), 105 + np.arange(k * 5, k * 5 + 5)]
            k_rate = np.repeat([15.0, 25.0, 25.0, 20.0], [15, 15, 5, 5])
            leak = -0.5 * k_rate * np.linalg.norm(sig["z2"]) * W[rows]
            if saturated:
                assert_close(xdot[rows], leak, what=f"leakage only on saturated joint {k + 1}")
            else:
                assert_close(xdot[rows], xdot_free[rows], what=f"learning on joint {k + 1}")
    assert hit > 0


@pytest.mark.parametrize("controller", ["ARNNServoController", "PDServoController", "BacksteppingServoController"])
def test_saturation_is_respected_at_every_sample_of_a_closed_loop(controller):
    """The servo design at h = 1 ms, 2 s against the plant: |tau_i| <= tau_max_i at every sample, and reached.

    The ARNN's design blends its reference in from the start state and then stays inside its limits
    (cosim.studies.startup); without the blend-in (``blend_time = 0``) its start-up reaches them, so
    the clip is exercised."""
    import plant
    from controller.fmu_spec import arnn_spec, backstepping_spec, pd_spec
    from controller.servo import servo_parameters
    from cosim.master.reference import SampledReference
    from cosim.experiments.scenarios import loop_connections
    from plant.fmu_spec import manipulator_spec

    arm = plant.paper_arm()
    spec = {"ARNNServoController": arnn_spec, "PDServoController": pd_spec}.get(controller)
    spec = spec(servo=True) if spec else backstepping_spec(arm, servo=True)
    changes = servo_parameters(1e-3, controller=controller)
    if controller == ID:
        changes["blend_time"] = 0.0
    values = parameter_values(controller, 3, 5 if controller == ID else 1, **changes)
    ref = SampledReference({"plant": manipulator_spec(arm), "controller": spec}, loop_connections(),
                           {"controller": values}, jit=False, chunk=500)
    record = [f"controller.tau[{i}]" for i in (1, 2, 3)]
    res = ref.run(h=1e-3, t_stop=2.0, record=record)
    assert not res.diverged
    limits = plant.paper.PAPER_TORQUE_LIMITS
    for i, lim in zip((1, 2, 3), limits):
        tau = res[f"controller.tau[{i}]"]
        assert len(tau) == 2001 and np.all(np.abs(tau) <= lim)
    assert any(np.any(np.abs(res[f"controller.tau[{i}]"]) == lim) for i, lim in zip((1, 2, 3), limits))


def test_baselines_saturate_like_their_references(rng):
    from controller.pd import pd_functions

    ps = ParameterSet.default("PDServoController", 3, 1).replace(saturation=1.0, tau_max=(1.0, 2.0, 3.0))
    fun = pd_functions(3, servo=True)
    for _ in range(10):
        t, q, qd = random_inputs(rng, 3)
        y = fun.output(t, np.zeros(0), np.r_[q, qd], ps.vector()).full().ravel()
        np.testing.assert_array_equal(y[:3], pd_reference(t, np.zeros(0), q, qd, as_dict(ps))[1]["tau"])
        assert np.all(np.abs(y[:3]) <= ps["tau_max"])
    import plant
    from controller.backstepping import backstepping_functions

    arm = plant.paper_arm()
    model = {k: (lambda *a, _f=getattr(arm, k): np.asarray(_f(*a)).reshape(_f.size_out(0))) for k in "MCGF"}
    ps = ParameterSet.default("BacksteppingServoController", 3, 1).replace(saturation=1.0, tau_max=(4.0, 2.0, 1.0))
    fun = backstepping_functions(arm, servo=True)
    clipped = 0
    for _ in range(10):
        t, q, qd = random_inputs(rng, 3)
        y = fun.output(t, np.zeros(0), np.r_[q, qd], ps.vector()).full().ravel()
        ref = backstepping_reference(t, np.zeros(0), q, qd, as_dict(ps), model)[1]
        assert_close(y[:3], ref["tau"], what="backstepping tau")
        assert np.all(np.abs(y[:3]) <= ps["tau_max"])
        clipped += int(np.sum(np.abs(y[:3]) == ps["tau_max"]))
    assert clipped > 0


# --- bad values -------------------------------------------------------------------------------

@pytest.mark.parametrize("name, value, range_text", [
    ("filter_omega", 0.0, "> 0"), ("filter_omega", -3.0, "> 0"), ("filter_omega", math.nan, "> 0"),
    ("filter_zeta", 0.0, "> 0"), ("filter_zeta", math.inf, "> 0"),
    ("tau_max", 0.0, "> 0"), ("tau_max", (150.0, -1.0, 20.0), "> 0"), ("tau_max", math.nan, "> 0"),
    ("W_max_G", 0.0, "> 0"), ("projection_tolerance", 0.0, "in (0, 1]"),
    ("projection_tolerance", 2.0, "in (0, 1]"), ("command_filter", 2.0, "in [0, 1]"),
    ("saturation", -1.0, "in [0, 1]"), ("projection", math.nan, "in [0, 1]"),
])
def test_bad_values_are_refused_naming_the_parameter_and_range(name, value, range_text):
    with pytest.raises(ParameterError) as err:
        ParameterSet.default(ID).replace(**{name: value})
    assert f"'{name}" in str(err.value) and range_text in str(err.value)


def test_servo_parameters_refuse_bad_arguments():
    from controller.servo import servo_parameters

    for kwargs, word in [(dict(h=0.0), "h"), (dict(h=math.nan), "h"), (dict(h=1e-3, margin=1.0), "margin"),
                         (dict(h=1e-3, tau_max=(1.0, 0.0, 2.0)), "tau_max"),
                         (dict(h=1e-3, controller="RBFNNController"), "RBFNNController")]:
        with pytest.raises(ParameterError, match=word):
            servo_parameters(**kwargs)


# --- the design rule --------------------------------------------------------------------------

def sampled_pd_limit(k_p: float, k_d: float) -> float:
    """The first ``h`` at which the zero-order-held double integrator ``q'' = -k_p q - k_d qd``
    (one mode: the gains times an eigenvalue of ``M^-1``), sampled and held over ``h``, has a loop
    matrix of spectral radius 1: a geometric scan by 1 % from far below, then bisection to 1e-10.
    An independent check of the design rule's Jury bounds."""
    def unstable(h: float) -> bool:
        loop = np.array([[1 - k_p * h * h / 2, h - k_d * h * h / 2], [-k_p * h, 1 - k_d * h]])
        return float(np.max(np.abs(np.linalg.eigvals(loop)))) >= 1.0

    lo = 1e-3 / max(k_d, math.sqrt(k_p))  # omega h = 1e-3: deep inside the stable region
    assert not unstable(lo)
    hi = lo
    while not unstable(hi):
        lo, hi = hi, hi * 1.01
    while hi / lo - 1 > 1e-10:
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if unstable(mid) else (mid, hi)
    return lo


def test_servo_design_puts_the_pd_parts_sampled_limit_at_margin_times_h():
    """L2 from lambda_min(M): the sampled limit of the PD part (sampled_pd_limit) is margin * h."""
    import plant
    from controller.servo import servo_parameters

    arm = plant.paper_arm()
    rng = np.random.default_rng(0)
    lam = min(np.linalg.eigvalsh(np.asarray(arm.M(q), float))[0] for q in rng.uniform(-1.2, 1.2, (4000, 3)))
    for h, margin in ((1e-3, 2.5), (5e-4, 3.0)):
        d = servo_parameters(h, margin=margin)
        assert d["tau_max"] == plant.paper.PAPER_TORQUE_LIMITS
        assert d["command_filter"] == d["projection"] == d["saturation"] == 1.0
        a = 1.0 / lam
        L1, L2 = d["L1"], d["L2"]
        assert sampled_pd_limit(a * (L1 * L2 + 1), a * L2) == pytest.approx(margin * h, rel=2e-2)
        pd = servo_parameters(h, margin=margin, controller="PDController")
        assert pd["L2"] == d["L2"] and pd["saturation"] == 1.0
        bs = servo_parameters(h, margin=margin, controller="BacksteppingController")
        assert sampled_pd_limit(a * (L1 * bs["L2"] + 1), a * bs["L2"] + L1) == pytest.approx(
            margin * h, rel=2e-2)
        ParameterSet.default(ID).replace(**d)  # every value in range


def test_controller_default_limits_are_the_plant_data():
    import plant

    assert tuple(ParameterSet.default(ID)["tau_max"]) == plant.paper.PAPER_TORQUE_LIMITS
    assert plant.paper.paper_manipulator("rod").tau_max == (150.0, 60.0, 20.0)
    with pytest.raises(plant.ParameterError, match=r"tau_max\[2\]"):
        plant.paper.paper_manipulator().with_values(tau_max=(150.0, 0.0, 20.0))
