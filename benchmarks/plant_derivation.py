"""How the cost of the symbolic plant grows with n: derivation time and CasADi expression size.

For n = 2..7 (the paper's links repeated, uniform rods) this prints the median
wall time of the symbolic derivation (M, C, G with symbolic parameters, and
the forward dynamics by a linear solve), the ``n_nodes`` of the SX functions
``M``, ``C``, ``G`` and ``qdd``, and the time of the exact Property 2 proof.
Run: ``.venv/bin/python benchmarks/plant_derivation.py [--repeats 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import casadi

from plant.arm import parameter_names
from plant.exact_algebra import vanishes_identically
from plant.lagrangian import lagrangian_expressions


def _derive(n: int):
    lagrangian_expressions.cache_clear()
    e = lagrangian_expressions(n)
    qdd = casadi.solve(e.M, e.tau - casadi.mtimes(e.C, e.qd) - e.G - e.F - e.tau_d)
    return e, qdd


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--n-max", type=int, default=7)
    ap.add_argument("--smoke", action="store_true", help="n = 2, 3 and one repeat: every part in seconds (CI)")
    args = ap.parse_args()
    if args.smoke:
        args.repeats, args.n_max = 1, 3
    print(f"{'n':>2} {'params':>6} {'derive [ms]':>12} {'n_nodes M':>10} {'C':>8} {'G':>6} {'qdd':>8} "
          f"{'proof P2 [s]':>13}")
    for n in range(2, args.n_max + 1):
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            e, qdd = _derive(n)
            times.append(time.perf_counter() - t0)
        fM = casadi.Function("M", [e.q, e.p], [e.M])
        fC = casadi.Function("C", [e.q, e.qd, e.p], [e.C])
        fG = casadi.Function("G", [e.q, e.p], [e.G])
        fq = casadi.Function("qdd", [e.t, e.q, e.qd, e.tau, e.p], [qdd])
        dM = casadi.reshape(casadi.mtimes(casadi.jacobian(casadi.vec(e.M), e.q), e.qd), n, n)
        N = dM - 2 * e.C
        t0 = time.perf_counter()
        proven, _ = vanishes_identically(casadi.Function("S", [e.q, e.qd, e.p], [N + N.T]))
        t_proof = time.perf_counter() - t0
        print(f"{n:>2} {len(parameter_names(n)):>6} {1e3 * statistics.median(times):>12.1f} {fM.n_nodes():>10} "
              f"{fC.n_nodes():>8} {fG.n_nodes():>6} {fq.n_nodes():>8} {t_proof:>10.2f}{'' if proven else ' (not proven!)'}")


if __name__ == "__main__":
    main()
