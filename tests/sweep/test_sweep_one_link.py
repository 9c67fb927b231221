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
exp(+-1370 e): the verdict is right for |e| > 5e-4, well inside the bisection
tolerance of 2 %.
"""

from __future__ import annotations

import math

import pytest

from cosim.studies.sweep import run_sweep
from cosim.experiments.closed_loop import ClosedLoop
from cosim.studies.plan import Recording

from tests.sweep.conftest import ONE_LINK_LENGTH, ONE_LINK_MASS

L1, L2 = 5.0, 10.0
H_STAR = 2.0 * ONE_LINK_MASS * ONE_LINK_LENGTH**2 / L2  # 0.2 s
RTOL = 0.02


def _loop(amplitude: float = 0.0) -> ClosedLoop:
    return ClosedLoop("pd1", "PD, one link", "PDController", plant="OneLinkPlant", n_joints=1,
                controller_parameters={"L1[1]": L1, "L2[1]": L2, "traj_amplitude[1]": amplitude})


def test_bisection_finds_the_closed_form_limit(one_link_fmus):
    study = run_sweep([_loop()], one_link_fmus, steps=[0.32, 0.16, 0.08, 0.04], t_stop=100.0, boundary_t_stop=100.0,
                      recording=Recording(sample=0.04, bound=1e6, e_tol=0.05), rtol=RTOL, workers=1)
    # the plant really is linear: gravity, Coulomb friction and the disturbance are off in the FMU
    ref = study.outcomes[next(r.key for r in study.rows if r.h == 0.04 and r.scheme == "gauss-seidel")]
    plant_p = ref.extras["parameters_in_effect"]["plant"]
    assert (plant_p["g"], plant_p["F_c[1]"], plant_p["F_v[1]"], plant_p["d_amp[1]"]) == (0.0, 0.0, 0.0, 0.0)
    gs = next(g for g in study.groups if g.scheme == "gauss-seidel")
    b = gs.bracket
    assert b.width() <= RTOL
    slack = 1e-3  # the band where a finite run cannot tell growth from decay (module docstring)
    assert b.h_lo <= H_STAR * (1 + slack) and b.h_hi >= H_STAR * (1 - slack), (b.h_lo, b.h_hi)
    assert gs.prediction.closed_form == pytest.approx(H_STAR, rel=1e-12)
    assert gs.prediction.h_limit == pytest.approx(H_STAR, rel=1e-7)
    # Jacobi: one step of delay; the measured bracket holds the numerically predicted limit
    jac = next(g for g in study.groups if g.scheme == "jacobi")
    assert jac.bracket.width() <= RTOL
    h_j = jac.prediction.h_limit
    assert jac.bracket.h_lo <= h_j * (1 + slack) and jac.bracket.h_hi >= h_j * (1 - slack), (jac.bracket, h_j)
    assert h_j < H_STAR / 2
    # the grid verdicts: stable below the limit, not stable above
    for r in study.rows:
        if r.phase == "grid" and r.scheme == "gauss-seidel":
            assert r.stable == (r.h < H_STAR), r


def test_zero_order_hold_gives_order_one_on_a_real_loop(one_link_fmus):
    # a moving reference q_d = 0.5 sin(t): the sampled loop converges to the continuous one as O(h)
    study = run_sweep([_loop(amplitude=0.5)], one_link_fmus, steps=[0.02, 0.01, 0.005, 0.0025, 0.00125],
                      t_stop=4.0, schemes=("gauss-seidel",), recording=Recording(sample=0.02),
                      bisect=False, predict=False, workers=1)
    (g,) = study.groups
    assert all(r.stable for r in study.rows)
    assert g.order.n_halvings >= 2
    assert g.order.p == pytest.approx(1.0, abs=0.15)
    assert all(math.isfinite(o.p) and abs(o.p - 1.0) < 0.2 for o in g.order.orders)
    # deviations from the finest run shrink with h
    dev = sorted((r.h, r.deviations[0].dev_max) for r in study.rows)
    assert dev[0][1] == 0.0 and all(a[1] < b[1] for a, b in zip(dev, dev[1:]))
