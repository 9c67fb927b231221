"""fmi3GetDirectionalDerivative (CasADi forward mode) and fmi3GetAdjointDerivative (CasADi
reverse mode) against central finite differences (of the FMU itself for the inputs, of the spec's
CasADi functions for the states) and against each other: the adjoint identity
v^T (J w) = (J^T v)^T w, and J built column by column equals J^T built row by row."""

from __future__ import annotations

from ctypes import c_double, c_size_t

import casadi
import numpy as np
import pytest

from fmi3_harness import OK, Slave3, built, doubles, unzipped, vrs

CASES = {
    # model: (unknowns, knowns), in FMI 3.0 variable names
    "ManipulatorPlant": (("der(x)", "qdd"), ("x", "tau", "m")),
    "ARNNController": (("tau", "der(W_M)", "der(W_F)"), ("q", "qd", "W_M", "W_F", "L1")),
    "PDController": (("tau",), ("q", "qd", "L2")),
}


def _running(tmp_path_factory, mid) -> Slave3:
    s = Slave3(unzipped(tmp_path_factory, built(tmp_path_factory, mid)))
    s.initialize()
    rng = np.random.default_rng(7)
    inputs = [v.name for v in s.md.modelVariables if v.causality == "input"]
    for k in range(20):
        s.set(**{n: 0.3 * rng.standard_normal(s.size[n]) for n in inputs})
        assert s.step(k * 1e-4, 1e-4)[0] == OK
    return s


def derivative(s, fn, unknowns, knowns, seed):
    n_unknown = sum(s.size[n] for n in unknowns)
    n_known = sum(s.size[n] for n in knowns)
    n_out = n_unknown if fn == "GetDirectionalDerivative" else n_known
    out = (c_double * n_out)()
    st = s(fn, vrs([s.vr[n] for n in unknowns]), c_size_t(len(unknowns)), vrs([s.vr[n] for n in knowns]),
           c_size_t(len(knowns)), doubles(seed), c_size_t(len(seed)), out, c_size_t(n_out))
    assert st == OK, s.last_error()
    return np.array(out[:])


def jacobians(s, unknowns, knowns):
    n_u = sum(s.size[n] for n in unknowns)
    n_k = sum(s.size[n] for n in knowns)
    jf = np.column_stack([derivative(s, "GetDirectionalDerivative", unknowns, knowns, np.eye(n_k)[j])
                          for j in range(n_k)])
    jr = np.vstack([derivative(s, "GetAdjointDerivative", unknowns, knowns, np.eye(n_u)[i])
                    for i in range(n_u)])
    return jf, jr


@pytest.mark.parametrize("mid", sorted(CASES))
def test_adjoint_identity_and_transpose(tmp_path_factory, mid):
    s = _running(tmp_path_factory, mid)
    unknowns, knowns = CASES[mid]
    jf, jr = jacobians(s, unknowns, knowns)
    assert np.any(jf != 0)
    scale = np.max(np.abs(jf))
    assert np.max(np.abs(jf - jr)) <= 1e-12 * scale
    rng = np.random.default_rng(1)
    for _ in range(5):
        v, w = rng.standard_normal(jf.shape[0]), rng.standard_normal(jf.shape[1])
        jw = derivative(s, "GetDirectionalDerivative", unknowns, knowns, w)
        jtv = derivative(s, "GetAdjointDerivative", unknowns, knowns, v)
        lhs, rhs = v @ jw, jtv @ w
        assert abs(lhs - rhs) <= 1e-12 * np.linalg.norm(v) * np.linalg.norm(w) * scale
    s.free()


def _vector(s, names):
    return np.concatenate([s.get(n) for n in names]) if names else np.zeros(0)


def test_directional_against_finite_differences(tmp_path_factory):
    """Plant: d(der(x), qdd)/d(tau) by central differences of the FMU, d der(x)/dx by central
    differences of the spec's ode at the FMU's (t, x, u, p)."""
    from cosim.registry import MODELS

    s = _running(tmp_path_factory, "ManipulatorPlant")
    jf, _ = jacobians(s, ("der(x)", "qdd"), ("tau",))
    tau = s.get("tau")
    fd = np.zeros_like(jf)
    for j in range(3):
        e = 1e-4 * np.eye(3)[j]
        s.set(tau=tau + e)
        hi = _vector(s, ["der(x)", "qdd"])
        s.set(tau=tau - e)
        lo = _vector(s, ["der(x)", "qdd"])
        fd[:, j] = (hi - lo) / 2e-4
    s.set(tau=tau)
    assert np.allclose(jf, fd, rtol=1e-7, atol=1e-7 * np.max(np.abs(jf)))

    spec = MODELS["ManipulatorPlant"].spec()
    params = [v.name for v in s.md.modelVariables
              if v.causality == "parameter" and v.name not in ("max_internal_step", "integrator")]
    p = _vector(s, params)
    x = s.get("x")
    t = 20 * 1e-4
    assert len(p) == len(spec.parameters) and len(x) == len(spec.states)
    jx, _ = jacobians(s, ("der(x)",), ("x",))
    f = lambda xx: np.array(spec.ode(t, xx, tau, p)).ravel()  # noqa: E731
    fd_x = np.column_stack([(f(x + 1e-6 * np.eye(6)[j]) - f(x - 1e-6 * np.eye(6)[j])) / 2e-6 for j in range(6)])
    assert np.allclose(jx, fd_x, rtol=1e-6, atol=1e-6 * np.max(np.abs(jx)))
    assert np.allclose(np.array(spec.ode(t, x, tau, p)).ravel(), s.get("der(x)"), rtol=1e-14, atol=1e-14)
    assert isinstance(spec.ode, casadi.Function)
    s.free()


def test_seed_sizes_and_kinds_checked(tmp_path_factory):
    s = _running(tmp_path_factory, "PDController")
    out = (c_double * 3)()
    args = (vrs([s.vr["tau"]]), c_size_t(1), vrs([s.vr["q"]]), c_size_t(1))
    assert s("GetDirectionalDerivative", *args, doubles([1, 0]), c_size_t(2), out, c_size_t(3)) == 3
    assert "nSeed = 2, but the value references name 3 elements" in s.last_error()
    s("Reset")
    s.initialize()
    assert s("GetAdjointDerivative", *args, doubles([1, 0, np.nan]), c_size_t(3), out, c_size_t(3)) == 3
    assert "seed[2] = nan is not finite" in s.last_error()
    s("Reset")
    s.initialize()
    bad = (vrs([s.vr["q"]]), c_size_t(1), vrs([s.vr["tau"]]), c_size_t(1))
    assert s("GetDirectionalDerivative", *bad, doubles([1, 0, 0]), c_size_t(3), out, c_size_t(3)) == 3
    assert "unknown q (vr" in s.last_error() and "is an input" in s.last_error()
    s.free()
