"""Observed order and deviation (cosim.studies.convergence) on data whose order is known by construction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.studies.convergence import asymptotic_range, common_instants, deviation, fitted_line, observed_orders
from cosim.studies.plan import halving_grid


@pytest.mark.parametrize("p", [1.0, 2.0, 0.5])
def test_order_of_exact_power_law(p):
    hs = halving_grid(4e-3, 1e-5)
    es = [3.7 * h**p for h in hs]
    orders = observed_orders(hs, es)
    assert len(orders) == len(hs) - 1
    assert all(o.p == pytest.approx(p, abs=1e-12) for o in orders)
    r = asymptotic_range(orders)
    assert r.p == pytest.approx(p, abs=1e-12)
    assert r.h_min == pytest.approx(min(hs)) and r.h_max == pytest.approx(max(hs))
    assert fitted_line(hs, es)[0] == pytest.approx(p, abs=1e-9)


def test_range_excludes_preasymptotic_steps_and_the_noise_floor(rng):
    # e = h (order 1) in the middle; a cubic term rules above 2 ms; a random floor near 2e-7 at the finest steps
    hs = halving_grid(1.6e-2, 1.25e-6, h_ref=1.6e-2)
    es = [h + 2e5 * h**3 + 2e-7 * (1 + 0.5 * rng.random()) for h in hs]
    orders = observed_orders(hs, es)
    tol = 0.15
    r = asymptotic_range(orders, tol=tol)
    assert r.p == pytest.approx(1.0, abs=0.05)
    assert r.h_max <= 2e-3 + 1e-12  # the steps where the cubic term rules are out
    inside = [o for o in orders if r.h_min * 2 - 1e-15 <= o.h <= r.h_max + 1e-15]
    assert len(inside) == r.n_halvings >= 4
    assert all(abs(o.p - r.p) <= tol for o in inside)
    coarser = [o for o in orders if o.h > r.h_max * 1.5]
    assert coarser and abs(min(coarser, key=lambda o: o.h).p - r.p) > tol


def test_orders_only_from_halvings_and_finite_errors():
    orders = observed_orders([1e-3, 5e-4, 3e-4, 1.5e-4], [1.0, 0.5, 0.4, 0.2])
    assert [(o.h, round(o.p, 12)) for o in orders] == [(1e-3, 1.0), (3e-4, 1.0)]
    bad = observed_orders([2e-3, 1e-3], [1.0, 0.0])
    assert len(bad) == 1 and math.isnan(bad[0].p)
    assert math.isnan(asymptotic_range(bad).p)


def test_deviation_at_common_instants_only():
    t_ref = np.arange(0, 101) * 1e-3  # fine run, 1 ms
    q_ref = np.column_stack([np.sin(t_ref), np.cos(t_ref)])
    t = np.arange(0, 26) * 4e-3  # coarse run, 4 ms
    q = np.column_stack([np.sin(t) + 1e-3 * t, np.cos(t) - 2e-3])
    ia, ib = common_instants(t, t_ref)
    assert len(ia) == 26 and np.allclose(t_ref[ib], t)
    dmax, drms, n = deviation(t, q, t_ref, q_ref)
    assert n == 26
    assert dmax[0] == pytest.approx(1e-3 * 0.1, rel=1e-9)
    assert dmax[1] == pytest.approx(2e-3, rel=1e-9) and drms[1] == pytest.approx(2e-3, rel=1e-9)
    assert drms[0] == pytest.approx(1e-3 * np.sqrt(np.mean(t**2)), rel=1e-9)
    dmax, _, n = deviation(t + 1e-4, q, t_ref, q_ref)
    assert n == 0 and np.all(np.isnan(dmax))
