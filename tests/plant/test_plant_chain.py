"""The spatial chain as data, and the planar arm as one case of it.

The planar arm's reference is its own Lagrangian derivation (:mod:`plant.lagrangian`), which
shares no code with the rigid-body algorithms of :mod:`plant.spatial`.

Tolerance 1e-12 relative (to the largest entry): M, C, G and the energy of a 1-6 link planar
arm are sums of a few dozen products of numbers of size 1e-2..1e2 in both derivations, each with
a rounding error of a few ulp (1e-16) per operation and chains of at most ~50 operations; the
observed differences are 3e-16..6e-15.

The forward dynamics are compared by their backward error: ``qdd`` of the chain must satisfy the
Lagrangian's eq. (1), ``|M qdd - r| <= 1e-13 (|M| |qdd| + |r|)`` with ``r = tau - C qd - G - F -
tau_d``, because a forward comparison would measure the conditioning of M (up to 1.3e3 for the
six-link arm) times the rounding of the reference's own solve (CasADi's symbolic QR: 4e-13 off
the 40-digit solution where the chain's L D L^T is 7e-15 off).  An L D L^T solve of a symmetric
positive definite matrix is backward stable with an error of a few n ulp, 1e-15 here; 1e-13 leaves
a factor of a hundred for the rounding of M and r themselves.
"""

from __future__ import annotations

import math

import casadi
import numpy as np
import pytest

import plant
from plant.chain import Body, Frame, Joint, SerialChain, merge_bodies, parameter_names
from plant.errors import ConfigurationError, ParameterError
from plant.spatial import derive_spatial

TOL = 1e-12
#: backward error of the forward dynamics (module docstring)
BACKWARD_TOL = 1e-13


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def backward_error(ref, t, q, qd, tau, qdd) -> float:
    """``|M qdd - r| / (|M| |qdd| + |r|)`` in the reference model's M and r (module docstring)."""
    M = np.array(ref.M(q))
    r = (tau - np.array(ref.C(q, qd)) @ qd - np.array(ref.G(q)).ravel() - np.array(ref.F(qd)).ravel()
         - np.array(ref.tau_d(t)).ravel())
    x = np.asarray(qdd, float).ravel()
    return float(np.linalg.norm(M @ x - r) / (np.linalg.norm(M) * np.linalg.norm(x) + np.linalg.norm(r)))


def random_manipulator(rng, n: int) -> plant.Manipulator:
    links = [plant.Link(m=rng.uniform(0.5, 5), l=rng.uniform(0.1, 0.6), r_c=rng.uniform(0.0, 0.5),
                        I_c=rng.uniform(0.001, 0.1)) for _ in range(n)]
    return plant.Manipulator(links, g=9.81, F_c=rng.uniform(0, 2, n), F_v=rng.uniform(0, 1, n),
                             d_amp=rng.uniform(0, 2, n), d_omega=1.3, payload=rng.uniform(0, 2))


@pytest.mark.parametrize("arm", [
    plant.paper_manipulator("tip"), plant.paper_manipulator("rod"),
    *(plant.example_arm(n) for n in (1, 2, 4, 6)),
], ids=lambda a: a.name)
def test_planar_arm_as_chain_equals_its_lagrangian(arm, rng):
    ref = plant.derive_model(arm)
    sp = derive_spatial(arm.chain())
    for _ in range(20):
        q, qd, tau = rng.uniform(-np.pi, np.pi, arm.n), rng.uniform(-3, 3, arm.n), rng.normal(0, 5, arm.n)
        t = rng.uniform(0, 5)
        assert rel(sp.M(q), ref.M(q)) < TOL
        assert rel(sp.C(q, qd), ref.C(q, qd)) < TOL
        assert rel(sp.G(q), ref.G(q)) < TOL
        assert rel(sp.F(qd), ref.F(qd)) < TOL
        assert rel(sp.tau_d(t), ref.tau_d(t)) < TOL
        assert rel(sp.energy(q, qd), ref.energy(q, qd)) < TOL
        assert backward_error(ref, t, q, qd, tau, sp.forward_dynamics(t, q, qd, tau)) < BACKWARD_TOL


def test_random_planar_arms_with_payload_as_chains(rng):
    for n in (2, 3, 5):
        arm = random_manipulator(rng, n)
        ref, sp = plant.derive_model(arm), derive_spatial(arm.chain())
        aba = casadi.Function("aba", [sp.t, sp.q, sp.qd, sp.tau],
                              [casadi.substitute(sp.aba_qdd_expr, sp.p, casadi.DM(sp.p_values))])
        for _ in range(10):
            q, qd, tau = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.normal(0, 5, n)
            assert rel(sp.M(q), ref.M(q)) < TOL
            assert rel(sp.C(q, qd), ref.C(q, qd)) < TOL
            assert rel(sp.G(q), ref.G(q)) < TOL
            assert backward_error(ref, 0.7, q, qd, tau, sp.forward_dynamics(0.7, q, qd, tau)) < BACKWARD_TOL
            assert backward_error(ref, 0.7, q, qd, tau, aba(0.7, q, qd, tau)) < BACKWARD_TOL


def test_planar_chain_carries_the_arm_data():
    arm = plant.paper_manipulator("rod")
    chain = arm.chain()
    assert chain.n == 3 and chain.gravity_direction == (0.0, -1.0, 0.0) and chain.g == arm.g
    assert chain.tau_max == arm.tau_max and chain.q0 == arm.q0 and chain.F_c == arm.F_c
    assert chain.tool.translation == (0.0, -arm.links[-1].l, 0.0)
    assert [b.mass for b in chain.bodies] == [lk.m for lk in arm.links]
    assert chain.joints[1].translation == (0.0, -arm.links[0].l, 0.0)


def test_parameters_of_a_chain_name_units_and_values():
    chain = plant.paper_manipulator("rod").chain()
    params = chain.parameters()
    assert tuple(v.name for v in params) == parameter_names(3) == chain.parameter_names
    by = {v.name: v for v in params}
    assert by["m[2]"].start == 3.2 and by["m[2]"].unit == "kg" and "link_2" in by["m[2]"].description
    assert by["c_y[1]"].start == -0.225 and by["I_zz[3]"].unit == "kg.m2"
    assert by["payload"].variability == "tunable" and by["m[1]"].variability == "fixed"
    assert by["F_v[1]"].unit == "N.m.s/rad"
    np.testing.assert_array_equal([v.start for v in params], chain.parameter_vector())
    back = chain.with_parameters({v.name: v.start for v in params})
    np.testing.assert_array_equal(back.parameter_vector(), chain.parameter_vector())


def test_with_parameters_changes_the_model_and_refuses_unknown_names():
    chain = plant.paper_manipulator("rod").chain()
    values = {v.name: v.start for v in chain.parameters()}
    values["m[3]"] = 2.5
    changed = chain.with_parameters(values)
    assert changed.bodies[2].mass == 2.5 and changed.joints == chain.joints
    with pytest.raises(ConfigurationError, match="unknown"):
        chain.with_parameters({**values, "max_internal_step": 1e-4})
    assert chain.with_parameters({**values, "max_internal_step": 1e-4}, strict=False).bodies[2].mass == 2.5
    values["I_xx[1]"] = 5.0  # I_xx > I_yy + I_zz: no body has that
    with pytest.raises(ParameterError, match="triangle"):
        chain.with_parameters(values)


def test_prismatic_joint_units_and_dynamics():
    """A prismatic joint lifting a mass: M = m, G = m g, in N and m."""
    chain = SerialChain([Joint("lift", "prismatic", axis=(0, 0, 1), lower=-1, upper=1)],
                        [Body("carriage", 2.5, (0.1, 0, 0), (0.01, 0, 0, 0.01, 0, 0.01))], payload=0.5)
    model = derive_spatial(chain)
    assert float(model.M([0.3])) == pytest.approx(3.0, rel=1e-15)
    assert float(model.G([0.3])) == pytest.approx(3.0 * 9.81, rel=1e-15)
    assert float(model.C([0.3], [2.0])) == 0.0
    units = {v.name: v.unit for v in chain.parameters()}
    assert units["q0[1]"] == "m" and units["F_c[1]"] == "N" and units["F_v[1]"] == "N.s/m"
    assert [s.unit for s in chain.signals()] == ["m", "m/s", "N"]


def test_revolute_pendulum_about_a_general_axis(rng):
    """A point mass on a rod turning about a unit axis a: M = m |a x c|^2, the moment of gravity."""
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)
    c = np.array([0.1, -0.3, 0.2])
    chain = SerialChain([Joint("j", axis=tuple(a))], [Body("bob", 2.0, tuple(c))])
    model = derive_spatial(chain)
    assert float(model.M([0.4])) == pytest.approx(2.0 * np.linalg.norm(np.cross(a, c)) ** 2, rel=1e-14)
    # G = -dV/dq ... V = -m g u_g . R(q) c: check G against a central difference of the energy
    h = 1e-6
    V = lambda q: float(model.energy([q], [0.0]))  # noqa: E731
    assert float(model.G([0.4])) == pytest.approx((V(0.4 + h) - V(0.4 - h)) / (2 * h), rel=1e-7)


def test_merge_bodies_matches_parallel_axis_by_hand():
    a = Body("a", 1.0, (1.0, 0.0, 0.0))
    b = Body("b", 3.0, (-1.0, 0.0, 0.0), (0.1, 0, 0, 0.2, 0, 0.3))
    m = merge_bodies("ab", [a, b])
    assert m.mass == 4.0 and m.com == (-0.5, 0.0, 0.0)
    # about the joint centre x = -0.5: a at distance 1.5, b at 0.5
    I_yy = 0.2 + 1.0 * 1.5**2 + 3.0 * 0.5**2
    np.testing.assert_allclose(m.inertia, (0.1, 0, 0, I_yy, 0, 0.3 + 1.0 * 1.5**2 + 3.0 * 0.5**2), rtol=1e-15)


@pytest.mark.parametrize("mass, inertia, what", [
    (-1.0, (0.1, 0, 0, 0.1, 0, 0.1), "mass"),
    (math.nan, (0.1, 0, 0, 0.1, 0, 0.1), "mass"),
    (1.0, (0.1, 0, 0, 0.1, 0, 0.3), "triangle"),
    (1.0, (-0.1, 0, 0, 0.1, 0, 0.1), "positive semi-definite"),
    (1.0, (0.1, 0.2, 0, 0.1, 0, 0.1), "positive semi-definite"),
])
def test_non_physical_bodies_are_refused_with_the_body_named(mass, inertia, what):
    with pytest.raises(ParameterError) as err:
        Body("forearm", mass, (0, 0, 0), inertia)
    assert "'forearm'" in str(err.value) and what in str(err.value)


def test_a_thin_rod_on_the_triangle_equality_is_physical():
    Body("rod", 1.0, (0, 0, 0), (1 / 12, 0, 0, 1 / 12, 0, 0.0))  # I_xx + I_zz = I_yy exactly
    Body("rod", 1.0, (0, 0, 0), (0.0833333, 0, 0, 0.0833333, 0, 0.1666666))  # disc, printed to 7 digits


def test_bad_joints_and_chains_are_refused():
    with pytest.raises(ConfigurationError, match="zero axis"):
        Joint("j", axis=(0, 0, 0))
    with pytest.raises(ConfigurationError, match="lower < upper"):
        Joint("j", lower=1.0, upper=-1.0)
    with pytest.raises(ConfigurationError, match="effort"):
        Joint("j", effort=0.0)
    with pytest.raises(ConfigurationError, match="rotation"):
        Joint("j", rotation=((1, 0, 0), (0, 2, 0), (0, 0, 1)))
    with pytest.raises(ConfigurationError, match="one per joint"):
        SerialChain([Joint("a"), Joint("b")], [Body("x", 1.0)])
    with pytest.raises(ConfigurationError, match="distinct"):
        SerialChain([Joint("a"), Joint("a")], [Body("x", 1.0), Body("y", 1.0)])
    with pytest.raises(ParameterError, match="payload"):
        SerialChain([Joint("a")], [Body("x", 1.0, (0.1, 0, 0))], payload=-1.0)
    with pytest.raises(ConfigurationError, match="unit vector"):
        SerialChain([Joint("a")], [Body("x", 1.0)], gravity_direction=(0, 0, -2))


def test_limits_and_default_initial_position():
    chain = SerialChain(
        [Joint("a", lower=0.5, upper=1.5, velocity=2.0, effort=10.0), Joint("b")],
        [Body("x", 1.0, (0.1, 0, 0)), Body("y", 1.0, (0.1, 0, 0))], tool=Frame("t", translation=(0.2, 0, 0)))
    assert chain.q0 == (1.0, 0.0)  # 0 is outside a's range: its middle
    lo, hi = chain.position_limits
    assert lo[0] == 0.5 and hi[0] == 1.5 and math.isinf(lo[1])
    assert chain.tau_max is None  # b has no effort limit
    q = chain.sample_positions(np.random.default_rng(1), 500)
    assert np.all((q[:, 0] >= 0.5) & (q[:, 0] <= 1.5)) and np.all(np.abs(q[:, 1]) <= np.pi)


def test_turn_and_slide_arm_matches_its_closed_form(rng):
    """A revolute joint about z carrying a slider along x with a point mass m at the slider:
    with rho = 0.3 + q2, T = (I1 qd1^2 + m (rho_dot^2 + rho^2 qd1^2)) / 2, so
    M = diag(I1 + m rho^2, m), C qd = (2 m rho qd1 qd2, -m rho qd1^2), and G = 0 (the motion is
    horizontal).  The prismatic joint's Coriolis term 2 omega x s qd is what this checks."""
    I1, m = 0.2, 1.5
    chain = SerialChain([Joint("turn"), Joint("slide", "prismatic", translation=(0.3, 0, 0), axis=(1, 0, 0))],
                        [Body("arm", 1.0, (0.0, 0, 0), (0.1, 0, 0, 0.1, 0, I1)), Body("slider", m)])
    model = derive_spatial(chain)
    aba = casadi.Function("aba", [model.q, model.qd, model.tau],
                          [casadi.substitute(model.aba_qdd_expr, model.p, casadi.DM(model.p_values))])
    bias = casadi.Function("bias", [model.q, model.qd, model.p], [model.bias_expr])  # RNEA with qdd = 0
    for _ in range(5):
        q, qd, tau = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2), rng.uniform(-3, 3, 2)
        rho = 0.3 + q[1]
        M = np.diag([I1 + m * rho**2, m])
        Cqd = np.array([2 * m * rho * qd[0] * qd[1], -m * rho * qd[0] ** 2])
        np.testing.assert_allclose(model.M(q), M, rtol=1e-14)
        np.testing.assert_allclose(np.array(model.C(q, qd)) @ qd, Cqd, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(np.array(model.G(q)).ravel(), 0.0, atol=1e-15)
        np.testing.assert_allclose(np.array(bias(q, qd, model.p_values)).ravel(), Cqd, rtol=1e-13, atol=1e-15)
        qdd = np.linalg.solve(M, tau - Cqd)
        np.testing.assert_allclose(np.array(model.forward_dynamics(0.0, q, qd, tau)).ravel(), qdd, rtol=1e-12)
        np.testing.assert_allclose(np.array(aba(q, qd, tau)).ravel(), qdd, rtol=1e-12)
