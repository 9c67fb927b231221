"""The sweep on a loop whose stability limit and convergence order are known in closed form.

The plant is one link with M = m l^2 = 1 kg m^2, gravity, friction and the
disturbance off (checked below), so q'' = tau / M: a double integrator.  The
PD law tau = L2 z2 + z1, z2 = z1' + L1 z1, on the zero-order-held sample is
u_k = -(L1 L2 + 1) q_k - L2 qd_k (reference at zero), and the exact
discretisation of the loop over one step h has the characteristic polynomial

    z^2 - (2 - a L2 h - a (L1 L2 + 1) h^2 / 2) z + (1 - a L2 h + a (L1 L2 + 1) h^2 / 2),  a = 1/M.

Jury: 1 + a1 + a0 = a Kp h^2 > 0; 1 - a1 + a0 = 4 - 2 a L2 h > 0, i.e.
h < 2 M / L2; |a0| < 1 gives h < 2 L2 / (L1 L2 + 1).  With L1 = 5 1/s and
L2 = 10 N m s/rad the first is binding: h* = 2 M / L2 = 0.2 s (the second is
20/51 = 0.392 s).  A run at h = h*(1 +- e) has a root near -(1 +- 2.7 e), so
over the 500 steps of a 100 s run the 0.1 rad start grows or decays by
exp(+-1370 e), and over the 250 steps before the verdict's t_settle = 50 s by
exp(+-685 e): the verdict is right for |e| > 1e-3, well inside the bisection
tolerance of 2 %.  The Jacobi loop (the torque of the previous sample) is
[[A, -B K], [I, 0]] on (x_k, x_{k-1}); its limit is where that matrix's
spectral radius reaches 1, found here by bisection on its eigenvalues.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.studies.sweep import run_sweep
from cosim.experiments.closed_loop import ClosedLoop
from cosim.studies.plan import Recording
from cosim.studies.verdict import Thresholds

from tests.sweep.conftest import ONE_LINK_LENGTH, ONE_LINK_MASS, one_link_manipulator

L1, L2 = 5.0, 10.0
M = ONE_LINK_MASS * ONE_LINK_LENGTH**2
H_STAR = 2.0 * M / L2  # 0.2 s
RTOL = 0.02


def jacobi_limit() -> float:
    """The Jacobi loop's limit from its closed-form matrix (module docstring), by bisection on rho."""
    def rho(h: float) -> float:
        A = np.array([[1.0, h], [0.0, 1.0]])
        BK = np.outer([h * h / (2 * M), h / M], [L1 * L2 + 1.0, L2])
        loop = np.block([[A, -BK], [np.eye(2), np.zeros((2, 2))]])
        return float(np.max(np.abs(np.linalg.eigvals(loop))))

    lo, hi = 1e-3, H_STAR
    assert rho(lo) < 1.0 <= rho(hi)
    while hi / lo - 1 > 1e-12:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if rho(mid) < 1.0 else (lo, mid)
    return lo


def _loop(amplitude: float = 0.0) -> ClosedLoop:
    return ClosedLoop("pd1", "PD, one link", "PDController", plant="OneLinkPlant", n_joints=1,
                controller_parameters={"L1[1]": L1, "L2[1]": L2, "traj_amplitude[1]": amplitude})


def test_stable_set_and_prediction_find_the_closed_form_limit(one_link_fmus):
    from controller.fmu_spec import pd_spec
    from plant.fmu_spec import manipulator_spec

    specs = {"OneLinkPlant": manipulator_spec(one_link_manipulator(), "OneLinkPlant"), "PDController": pd_spec(n=1)}
    study = run_sweep([_loop()], one_link_fmus, steps=[0.32, 0.16, 0.08, 0.04], t_stop=100.0, boundary_t_stop=100.0,
                      recording=Recording(sample=0.04, bound=1e6, thresholds=Thresholds(t_settle=50.0)),
                      rtol=RTOL, workers=1, predict=True, specs=specs)
    # the plant really is linear: gravity, Coulomb friction and the disturbance are off in the FMU
    ref = study.outcomes[next(r.key for r in study.rows if r.h == 0.04 and r.scheme == "gauss-seidel")]
    plant_p = ref.extras["parameters_in_effect"]["plant"]
    assert (plant_p["g"], plant_p["F_c[1]"], plant_p["F_v[1]"], plant_p["d_amp[1]"]) == (0.0, 0.0, 0.0, 0.0)
    slack = 1e-3  # the band where a finite run cannot tell growth from decay (module docstring)
    h_jacobi = jacobi_limit()
    assert h_jacobi < H_STAR / 2
    for g, h_limit in ((next(g for g in study.groups if g.scheme == s), h) for s, h in
                       (("gauss-seidel", H_STAR), ("jacobi", h_jacobi))):
        lo, hi = g.stable_set.guaranteed()
        assert hi / lo - 1 <= RTOL
        assert lo <= h_limit * (1 + slack) and hi >= h_limit * (1 - slack), (g.scheme, lo, hi)
        assert [iv.lo for iv in g.stable_set.intervals()] == [0.04]  # one interval, from the grid's bottom
        # the linearised step is exact on a linear loop, and the window's product is J^N, whose spectral
        # radius is rho(J)^N: the estimate crosses 0 where rho(J) = 1, inside the bisection's bracket.
        # The slack 1e-6 covers the subspace's alignment, (|z_3| / |z_2|)^N over N >= 125 steps, and
        # rounding in log rho (1e-13 against a slope d log rho / d log h of order 1 at the crossing)
        p = g.prediction
        assert p.h_stable <= h_limit * (1 + 1e-6) and p.h_unstable >= h_limit * (1 - 1e-6), (g.scheme, p)
    # the grid verdicts: stable below the limit, not stable above
    for r in study.rows:
        if r.phase == "grid" and r.scheme == "gauss-seidel":
            assert r.stable == (r.h < H_STAR), r


def test_zero_order_hold_gives_order_one_on_a_real_loop(one_link_fmus):
    # a moving reference q_d = 0.5 sin(t): the sampled loop converges to the continuous one as O(h)
    study = run_sweep([_loop(amplitude=0.5)], one_link_fmus, steps=[0.02, 0.01, 0.005, 0.0025, 0.00125],
                      t_stop=4.0, schemes=("gauss-seidel",), recording=Recording(sample=0.02),
                      bisect=False, workers=1)
    (g,) = study.groups
    assert all(r.stable for r in study.rows)
    assert g.order.n_halvings >= 2
    assert g.order.p == pytest.approx(1.0, abs=0.15)
    assert all(math.isfinite(o.p) and abs(o.p - 1.0) < 0.2 for o in g.order.orders)
    # deviations from the finest run shrink with h
    dev = sorted((r.h, r.deviations[0].dev_max) for r in study.rows)
    assert dev[0][1] == 0.0 and all(a[1] < b[1] for a, b in zip(dev, dev[1:]))
