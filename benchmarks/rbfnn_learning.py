"""Does the RBFNN baseline learn?  Its network's share of the torque and its approximation error.

Runs the paper's setting (``h = 1e-5 s``, 10 s, disturbance on) as the
monolithic sampled reference (:class:`cosim.master.reference.SampledReference`,
the same CasADi functions the FMUs are generated from, the master's exchange
and RK4 schedule) and prints, per joint:

* the RMS of the network output ``y_hat`` and of the torque ``tau`` after the
  transient (``t >= 2 s``) and their ratio, the share of the torque the
  network carries;
* the RMS of the approximation error ``y_hat - f`` against the true
  ``f = M(q) qdd_d + C(q, qd) qd + G(q) + F(qd)`` evaluated with the plant's
  functions (``plant.paper_arm()``) on the recorded ``q, qd`` (``qdd_d``
  analytic), over the first second and over the last five seconds, and the
  ratio of the two (also against ``f + tau_d``, the whole term including the
  disturbance);
* the tracking error RMS of ``z1`` after the transient for the RBFNN, the
  ARNN and PD, from the same reference at the same ``h``;
* with ``--stable-h``, whether 10 s runs at a few larger ``h`` stay bounded
  (the divergence bound of the scenarios), a rough largest stable step.

Usage::

    .venv/bin/python benchmarks/rbfnn_learning.py [--h 1e-5] [--stable-h] [--set k_W=2000 ...]
    .venv/bin/python benchmarks/rbfnn_learning.py --smoke   # 0.2 s runs, --stable-h at two steps (CI)

The windows are those of a 10 s run (after the transient: t >= 2 s; first: t <= 1 s; last:
the last 5 s); a shorter ``--t-stop`` scales them (t >= t_stop / 5, t <= t_stop / 10, the
second half).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from cosim.experiments.experiment import reference_for  # noqa: E402
from cosim.experiments.scenarios import ARNN_DIST, PD_DIST, RBFNN_DIST, T_STOP, TRANSIENT  # noqa: E402

N = 3


def _record(controller_has_y_hat: bool) -> list[str]:
    names = [f"plant.{b}[{i}]" for b in ("q", "qd") for i in range(1, N + 1)]
    blocks = ("tau", "z1", "y_hat") if controller_has_y_hat else ("tau", "z1")
    names += [f"controller.{b}[{i}]" for b in blocks for i in range(1, N + 1)]
    return names


def simulate(run, h: float, t_stop: float, controller: dict | None = None, record_every: int | None = None):
    """The sampled reference of ``run`` with controller parameter overrides; (result, record names)."""
    ref = reference_for(run, extra_parameters={"controller": dict(controller or {})})
    rec = _record(run is not PD_DIST)
    every = record_every or max(1, round(1e-3 / h))
    return ref.run(h=h, t_stop=t_stop, record=rec, record_every=every), rec


def stack(res, base: str) -> np.ndarray:
    """``(len(time), n)`` array of ``base[1..n]``."""
    return np.stack([res.signals[f"{base}[{i}]"] for i in range(1, N + 1)], axis=1)


def true_term(t: np.ndarray, q: np.ndarray, qd: np.ndarray, with_disturbance: bool = False) -> np.ndarray:
    """``f = M(q) qdd_d + C(q, qd) qd + G(q) + F(qd)`` (+ ``tau_d(t)``) on the recorded states."""
    import plant

    arm = plant.paper_arm()
    amp, om = np.array([1.0, 0.5, 1.0]), np.array([1.5, 2.0, 1.5])
    qdd_d = -amp * om**2 * np.sin(om * t[:, None])
    qs, qds, Ts = q.T, qd.T, t.reshape(1, -1)
    Mf, Cf, Gf, Ff = (f.map(len(t)) for f in (arm.M, arm.C, arm.G, arm.F))
    M = np.asarray(Mf(qs)).reshape(N, len(t), N)  # map horzcats the n x n matrices: [k, t*n + j]
    C = np.asarray(Cf(qs, qds)).reshape(N, len(t), N)
    f = (np.einsum("ktj,tj->tk", M, qdd_d) + np.einsum("ktj,tj->tk", C, qd)
         + np.asarray(Gf(qs)).T + np.asarray(Ff(qds)).T)
    if with_disturbance:
        # the run's disturbance: d_amp = 2 N.m on every joint, d_omega = 1 rad/s (paper values)
        f = f + 2.0 * np.sin(t)[:, None]
    return f


def rms(a: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(a[mask] ** 2, axis=0))


def fmt(v) -> str:
    return "  ".join(f"{x:9.4g}" for x in np.atleast_1d(v))


def windows(t_stop: float) -> tuple[float, float, float]:
    """``(transient, first, last)``: metrics after ``transient``, the first ``first`` and the last
    ``last`` seconds: 2, 1 and 5 s of a 10 s run, scaled down for a shorter one."""
    return min(TRANSIENT, t_stop / 5), min(1.0, t_stop / 10), min(5.0, t_stop / 2)


def learning_report(res, t_stop: float = T_STOP) -> dict:
    t = res.time
    q, qd, tau, y_hat = stack(res, "plant.q"), stack(res, "plant.qd"), stack(res, "controller.tau"), \
        stack(res, "controller.y_hat")
    transient, first_s, last_s = windows(t_stop)
    after = t >= transient
    first, last = t <= first_s, t >= t_stop - last_s
    share = rms(y_hat, after) / rms(tau, after)
    out = {"rms_y_hat": rms(y_hat, after), "rms_tau": rms(tau, after), "share": share}
    for key, dist in (("f", False), ("f+tau_d", True)):
        e = y_hat - true_term(t, q, qd, dist)
        out[key] = (rms(e, first), rms(e, last), rms(e, first) / rms(e, last))
    out["rms_f_after"] = rms(true_term(t, q, qd), after)
    # the error of an untrained network (y_hat = 0) over the first second: the ratio without the
    # start-up overshoot of the weights
    out["rms_f_first"] = rms(true_term(t, q, qd), first)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", type=float, default=1e-5, help="communication step (s), default the paper's 1e-5")
    ap.add_argument("--t-stop", type=float, default=T_STOP)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="RBFNN controller parameter override (FMU name), repeatable")
    ap.add_argument("--stable-h", action="store_true", help="also try larger h for a rough stability limit")
    ap.add_argument("--no-compare", action="store_true", help="skip the ARNN and PD runs")
    ap.add_argument("--smoke", action="store_true",
                    help="0.2 s runs, --stable-h at two steps: every part in seconds (figures not meaningful)")
    args = ap.parse_args(argv)
    stable_steps = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3)
    if args.smoke:
        args.t_stop, args.stable_h, stable_steps = 0.2, True, (1e-4, 1e-3)
    over = {}
    for item in args.set:
        name, _, value = item.partition("=")
        over[name] = float(value)

    res, _ = simulate(RBFNN_DIST, args.h, args.t_stop, over)
    if res.divergence is not None:
        print(f"RBFNN diverged: {res.divergence}")
        return 1
    rep = learning_report(res, args.t_stop)
    transient, first_s, last_s = windows(args.t_stop)
    print(f"RBFNN learning, h = {args.h:g} s, {args.t_stop:g} s, disturbance on, overrides {over or 'none'}")
    print(f"{'joint':38s}{fmt(np.arange(1, N + 1))}")
    print(f"{f'RMS tau, t >= {transient:g} s (N.m)':38s}{fmt(rep['rms_tau'])}")
    print(f"{f'RMS y_hat, t >= {transient:g} s (N.m)':38s}{fmt(rep['rms_y_hat'])}")
    print(f"{f'RMS f, t >= {transient:g} s (N.m)':38s}{fmt(rep['rms_f_after'])}")
    print(f"{'share RMS y_hat / RMS tau':38s}{fmt(rep['share'])}")
    for key in ("f", "f+tau_d"):
        a, b, ratio = rep[key]
        print(f"{f'RMS(y_hat - {key}), t <= {first_s:g} s':38s}{fmt(a)}")
        print(f"{f'RMS(y_hat - {key}), t >= {args.t_stop - last_s:g} s':38s}{fmt(b)}")
        print(f"{'  ratio first / last':38s}{fmt(ratio)}")
        if key == "f":
            print(f"{f'RMS f, t <= {first_s:g} s (y_hat = 0 error)':38s}{fmt(rep['rms_f_first'])}")
            print(f"{f'  ratio RMS f(t <= {first_s:g} s) / last':38s}{fmt(rep['rms_f_first'] / b)}")

    figs = {}
    for j in range(N):
        figs[f"share_{j + 1}"] = f"{100 * rep['share'][j]:.0f}"
        figs[f"rms_f_after_{j + 1}"] = f"{rep['rms_f_after'][j]:.1f}"
        a, b, ratio = (x[j] for x in rep["f"])
        figs[f"err_first_{j + 1}"], figs[f"err_last_{j + 1}"] = f"{a:.1f}", f"{b:.1f}"
        figs[f"err_ratio_{j + 1}"] = f"{ratio:.1f}"
    print("figures: " + ", ".join(f"{k} = {v}" for k, v in figs.items()))

    runs = [("RBFNN", res)]
    if not args.no_compare:
        for label, run in (("ARNN", ARNN_DIST), ("PD", PD_DIST)):
            r, _ = simulate(run, args.h, args.t_stop)
            runs.append((label, r))
    print(f"\nTracking error RMS(z1), t >= {transient:g} s (rad), h = {args.h:g} s")
    for label, r in runs:
        if r.divergence is not None:
            print(f"{label:38s}diverged at t = {r.divergence.time:g} s")
            continue
        z1 = stack(r, "controller.z1")
        print(f"{label:38s}{fmt(rms(z1, r.time >= transient))}")

    if args.stable_h:
        print(f"\nRBFNN, {args.t_stop:g} s runs at larger h (bounded = no divergence, |values| < 1e6):")
        for h in stable_steps:
            r, _ = simulate(RBFNN_DIST, h, args.t_stop, over)
            if r.divergence is None:
                e = rms(stack(r, "controller.z1"), r.time >= transient)
                # 10 mrad RMS: several times the h = 1e-5 error, the loop oscillates instead of tracking
                verdict = "bounded, tracks" if np.all(e < 0.01) else "bounded, but tracking lost"
                print(f"  h = {h:g} s: {verdict}, RMS z1 (t >= {transient:g} s) {fmt(e)}")
            else:
                print(f"  h = {h:g} s: diverged at t = {r.divergence.time:g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
