"""Deviation between runs at different steps, and the observed convergence order.

Deviation (:func:`deviation`)
-----------------------------
Two runs are compared at the instants both recorded (times equal to
``1e-9 s``; with the halving grid of :mod:`cosim.studies.plan` the coarser run's
recorded instants are all recorded by the finer one), per joint:

.. math::

    e^{max}_i = \\max_k |q_i^{(h)}(t_k) - q_i^{ref}(t_k)|, \\qquad
    e^{rms}_i = \\sqrt{\\tfrac{1}{K}\\sum_k (q_i^{(h)}(t_k) - q_i^{ref}(t_k))^2}

The table's reference is the finest grid step of the same loop, variation
and scheme.

Observed order (:func:`observed_orders`, :func:`asymptotic_range`)
-------------------------------------------------------------------
For halvings ``h, h/2, h/4`` the order is

.. math::  p = \\log_2 (e_h / e_{h/2})

With the exact solution unknown, ``e_h`` is taken as the *successive
difference* ``e_h = max_{i,k} |q^{(h)} - q^{(h/2)}|``: if the error is
``c h^p + O(h^{p+1})`` then ``e_h = c (1 - 2^{-p}) h^p + ...`` and the ratio
gives ``p`` without the bias that measuring against a finest run ``h_min``
adds (``(h - h_min)/(h/2 - h_min)`` is not 2).  A zero-order hold gives
``p = 1`` (the sampled loop differs from the continuous one by ``O(h)``).

The range where the order *holds* is the longest run of consecutive
halvings whose orders all lie within ``tol`` (default 0.3) of their median;
too coarse steps (pre-asymptotic) and too fine ones (round-off, or the
discontinuous ``sgn`` terms) fall outside it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Instants closer than this (s) are the same instant.
TIME_TOL = 1e-9


def common_instants(t_a: np.ndarray, t_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(ia, ib)`` of the instants recorded in both ``t_a`` and ``t_b`` (both ascending)."""
    ka = np.round(np.asarray(t_a) / TIME_TOL).astype(np.int64)
    kb = np.round(np.asarray(t_b) / TIME_TOL).astype(np.int64)
    _, ia, ib = np.intersect1d(ka, kb, assume_unique=False, return_indices=True)
    return ia, ib


def deviation(t: np.ndarray, q: np.ndarray, t_ref: np.ndarray, q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """``(max per joint, RMS per joint, number of common instants)``; NaN when none are common."""
    ia, ib = common_instants(t, t_ref)
    n = q.shape[1] if q.ndim == 2 else q_ref.shape[1]
    if ia.size == 0:
        return np.full(n, np.nan), np.full(n, np.nan), 0
    d = np.asarray(q)[ia] - np.asarray(q_ref)[ib]
    return np.max(np.abs(d), axis=0), np.sqrt(np.mean(d * d, axis=0)), int(ia.size)


@dataclass(frozen=True)
class Order:
    """The order from the halving ``h -> h/2``: ``p = log2(e_h / e_{h/2})``."""

    h: float
    e_h: float
    e_half: float
    p: float


def observed_orders(hs: Sequence[float], es: Sequence[float]) -> list[Order]:
    """Orders of every consecutive halving pair in ``(hs, es)`` (any order; non-halvings skipped)."""
    pairs = sorted((float(h), float(e)) for h, e in zip(hs, es))
    out = []
    for (h2, e2), (h1, e1) in zip(pairs, pairs[1:]):
        if abs(h1 / h2 - 2.0) > 1e-6:
            continue
        p = math.log2(e1 / e2) if e1 > 0 and e2 > 0 and math.isfinite(e1) and math.isfinite(e2) else math.nan
        out.append(Order(h1, e1, e2, p))
    return sorted(out, key=lambda o: -o.h)


@dataclass(frozen=True)
class OrderRange:
    """The observed order and the step range where it holds."""

    p: float
    h_min: float
    h_max: float
    n_halvings: int
    orders: tuple[Order, ...]

    def describe(self) -> str:
        if not math.isfinite(self.p):
            return "no order (fewer than two usable halvings)"
        return (f"p = {self.p:.2f} for h in [{self.h_min:.4g}, {self.h_max:.4g}] s "
                f"({self.n_halvings} halving{'s' if self.n_halvings != 1 else ''})")


def asymptotic_range(orders: Sequence[Order], tol: float = 0.3) -> OrderRange:
    """The longest run of consecutive halvings with orders within ``tol`` of their median.

    ``p`` is that median; the range is from the finest ``h/2`` to the
    coarsest ``h`` of the run.  Ties go to the finer run (closer to the
    asymptotic regime).
    """
    finite = sorted([o for o in orders if math.isfinite(o.p)], key=lambda o: o.h)
    best: list[Order] = []
    for i in range(len(finite)):
        for j in range(i + 1, len(finite) + 1):
            run = finite[i:j]
            if any(abs(b.h / a.h - 2.0) > 1e-6 for a, b in zip(run, run[1:])):
                break  # not consecutive halvings: no longer run starts at i
            med = float(np.median([o.p for o in run]))
            if all(abs(o.p - med) <= tol for o in run) and len(run) > len(best):
                best = run
    if not best:
        return OrderRange(math.nan, math.nan, math.nan, 0, tuple(orders))
    med = float(np.median([o.p for o in best]))
    return OrderRange(med, best[0].h / 2.0, best[-1].h, len(best), tuple(orders))


def fitted_line(hs: Sequence[float], es: Sequence[float]) -> tuple[float, float]:
    """Least-squares ``(p, c)`` of ``log e = log c + p log h`` (for the plot's fitted line)."""
    h, e = np.asarray(hs, float), np.asarray(es, float)
    ok = (h > 0) & (e > 0) & np.isfinite(e)
    if ok.sum() < 2:
        return math.nan, math.nan
    p, logc = np.polyfit(np.log(h[ok]), np.log(e[ok]), 1)
    return float(p), float(math.exp(logc))
