"""Every shipped robot's dynamics against Pinocchio on the same URDF file.

For each robot of :func:`plant.robot_names`, with and without a 1.5 kg payload at the tool frame,
over 1,000 seeded random states within the joint limits (``q`` uniform in the limits, ``[-pi, pi]``
for a continuous joint; ``qd`` uniform within the velocity limits; ``tau`` uniform within the
effort limits): ``M``, ``C`` (Pinocchio's ``computeCoriolisMatrix``), ``G`` and the forward
dynamics (Pinocchio's ``aba``) agree within 1e-12, relative in the Frobenius (vector 2-) norm.

Why 1e-12 holds.  Both codes evaluate the same rigid-body quantities in IEEE double precision
with different operation orders (CRBA and RNEA in the moving frames here, Pinocchio's spatial
algebra there), both calling the same libm for the sines and cosines, so the comparison is
deterministic for the seeded states.  Each entry of M, C, G is a sum of products of the URDF's
numbers along chains of at most ~10 n operations, so each code's relative rounding error is a few
1e-15 (measured over the 1,000 states: M 1.4e-15, C 1e-14, G 5e-15 at most, 100 times below the
tolerance).  The forward dynamics add a solve, whose error is that of M and of ``tau - C qd - G``
amplified by at most the componentwise (Skeel) condition number ``|| |M^-1| |M| ||``: it stays
below 1.3e3 for these arms (the normwise condition number reaches 2.5e4 for the UR10, but the
rounding errors are componentwise relative), so the first-order estimate is 1.3e3 x 1.4e-15 =
1.8e-12 where the errors of the two codes line up worst, and the measured worst is 1e-13 (the
Kinova Jaco 2 with the payload), ten times below 1e-12.  The test checks the Skeel number stays
below 2e3, so an arm for which this reasoning would no longer hold shows up as that, not as a
flaky tolerance.
"""

from __future__ import annotations

import casadi
import numpy as np
import pytest

import plant
from pinocchio_reference import pinocchio_model, terms

STATES = 1000
TOL = 1e-12
#: the componentwise condition number of M the 1e-12 argument needs (module docstring)
MAX_SKEEL = 2000.0
PAYLOAD = 1.5


def batched(f: casadi.Function, *columns: np.ndarray) -> np.ndarray:
    """``f`` on ``K`` samples (one per column): shape ``(K, rows, cols)``."""
    K = columns[0].shape[1]
    out = np.array(f.map(K)(*columns))
    r, c = f.size_out(0)
    return out.reshape(r, K, c).transpose(1, 0, 2)


@pytest.fixture(scope="module", params=plant.robot_names())
def name(request):
    return request.param


@pytest.mark.parametrize("payload", [0.0, PAYLOAD])
def test_dynamics_equal_pinocchio(name, payload):
    chain = plant.robot(name, payload=payload)
    model = plant.derive_model(chain)
    reference = pinocchio_model(name, payload)
    data = reference.createData()
    rng = np.random.default_rng(2022 + len(name))
    n = chain.n
    Q = chain.sample_positions(rng, STATES)
    QD = rng.uniform(-1, 1, (STATES, n)) * chain.velocity_limits
    TAU = rng.uniform(-1, 1, (STATES, n)) * chain.effort_limits
    zero = np.zeros((STATES, n))
    # friction and the disturbance are not part of Pinocchio's aba: tau - F - tau_d with F = tau_d = 0
    fd = model.forward_dynamics_p
    p = model.p_values.copy()
    for kind in ("F_c", "F_v", "d_amp"):
        p[[model.p_names.index(f"{kind}[{k}]") for k in range(1, n + 1)]] = 0.0
    ours = {
        "M": batched(model.M, Q.T),
        "C": batched(model.C, Q.T, QD.T),
        "G": batched(model.G, Q.T)[:, :, 0],
        "qdd": batched(fd, zero[:, :1].T, Q.T, QD.T, TAU.T, np.tile(p[:, None], STATES))[:, :, 0],
    }
    worst = dict.fromkeys(ours, 0.0)
    skeel = 0.0
    for k in range(STATES):
        M, C, G, qdd = terms(reference, data, Q[k], QD[k], TAU[k])
        for key, ref in (("M", M), ("C", C), ("G", G), ("qdd", qdd)):
            err = np.linalg.norm(ours[key][k] - ref) / np.linalg.norm(ref)
            worst[key] = max(worst[key], err)
        skeel = max(skeel, np.linalg.norm(np.abs(np.linalg.inv(M)) @ np.abs(M), 2))
    assert skeel < MAX_SKEEL, f"{name}: the tolerance argument needs cond(M) < {MAX_SKEEL}, got {skeel:.3g}"
    assert all(v < TOL for v in worst.values()), (name, payload, worst)


def test_the_payload_is_at_the_tool_frame(name):
    """With a payload, G changes by the weight of a point at the tool frame (and nothing else)."""
    chain = plant.robot(name)
    a, b = plant.derive_model(chain), plant.derive_model(chain.with_values(payload=PAYLOAD))
    lo, hi = pinocchio_model(name), pinocchio_model(name, PAYLOAD)
    da, db = lo.createData(), hi.createData()
    q = chain.sample_positions(np.random.default_rng(5), 1)[0]
    dG = np.array(b.G(q)).ravel() - np.array(a.G(q)).ravel()
    dG_ref = terms(hi, db, q, q * 0, q * 0)[2] - terms(lo, da, q, q * 0, q * 0)[2]
    assert np.linalg.norm(dG) > 1e-3 * PAYLOAD  # the payload is felt
    np.testing.assert_allclose(dG, dG_ref, rtol=0, atol=1e-12 * np.linalg.norm(dG_ref) + 1e-14)


def test_named_robots_are_read_as_documented():
    ur5, panda, kinova = plant.robot("ur5"), plant.robot("panda"), plant.robot("kinova")
    assert ur5.n == 6 and ur5.tool.name == "tool0" and ur5.tau_max == (150.0,) * 3 + (28.0,) * 3
    assert panda.n == 7 and panda.tool.name == "panda_hand_tcp"
    assert "panda_leftfinger" in panda.bodies[-1].name and panda.F_v == (0.003,) * 7
    assert np.isinf(kinova.joints[0].lower) and kinova.joints[1].lower == pytest.approx(0.820304748437)
    assert set(plant.robot_names()) >= {"ur5", "ur10", "panda", "xarm7", "kinova"}
    with pytest.raises(plant.ConfigurationError, match="unknown robot 'ur7'"):
        plant.robot("ur7")
