"""``arnn-cosim verify``: Properties 1-3 of the derived and the printed manipulator models.

Prints a table for people (default) or JSON for programs (``--json``).  The
exit status is 0 when every model comes out as expected (the derived models:
M symmetric positive definite and Property 2 PROVEN; the printed model:
Property 2 FAILS), 1 otherwise, 2 for bad input (an unknown robot, a URDF the plant refuses).

``--robot NAME`` (a robot of :func:`plant.robot_names`) and ``--urdf FILE`` (any URDF file, read by
:func:`plant.from_urdf`) check spatial arms, derived by the rigid-body algorithms
(:mod:`plant.spatial`); given alone they replace the default list of models.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from cosim.commands.robot import add_arm_options

#: name on the command line -> (what it is, expected Property 2 verdict)
MODELS: dict[str, tuple[str, str]] = {
    "tip": ("paper arm, point masses at the link tips (default link model)", "PROVEN"),
    "rod": ("paper arm, uniform rods", "PROVEN"),
    "printed": ("the paper's printed M, C, G, transcribed literally", "FAILS"),
    "n2": ("example 2-link arm (the paper's links 1-2, rods)", "PROVEN"),
    "n6": ("example 6-link arm (the paper's links repeated, rods)", "PROVEN"),
}


#: The most samples (and K) a check takes: a million samples of a 3-link model take about 40 s
#: and 0.8 GB, of the 6-link one 80 s and 2.7 GB (measured with --no-proof).
MAX_SAMPLES = 1_000_000


def _whole(text: str, what: str, lower: int, upper: int | None = None) -> int:
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if k < lower or (upper is not None and k > upper):
        hint = f" and at most {upper}" if upper is not None else ""
        why = (f"; a million samples already take about 40 s and 0.8 GB per 3-link model (2.7 GB for n6)"
               if upper == MAX_SAMPLES else "")
        raise argparse.ArgumentTypeError(f"{text}: {what} must be at least {lower}{hint}{why}")
    return k


def _samples(text: str) -> int:
    return _whole(text, "the number of samples", 1, MAX_SAMPLES)


def _seed(text: str) -> int:
    return _whole(text, "the seed of numpy.random.default_rng", 0)


def _speed(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: the velocity range must be a finite number > 0 rad/s")
    return x


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``verify`` options (no heavy imports here)."""
    parser.add_argument("--model", action="append", choices=sorted(MODELS), dest="models",
                        help="model to check (repeatable; default: all of " + ", ".join(MODELS) + ")")
    add_arm_options(parser, "check", repeatable=True)
    parser.add_argument("--samples", type=_samples, default=2000,
                        help=f"workspace samples for Properties 1 and 3, 1 to {MAX_SAMPLES} (default 2000)")
    parser.add_argument("-K", type=_samples, default=1000, dest="K",
                        help=f"random (q, qd, x) for the numerical part of Property 2, 1 to {MAX_SAMPLES} "
                             "(default 1000)")
    parser.add_argument("--seed", type=_seed, default=2022,
                        help="seed of numpy.random.default_rng, a whole number >= 0 (default 2022)")
    parser.add_argument("--qd-max", type=_speed, default=5.0,
                        help="velocity range |qd_i| <= qd_max for Properties 2 and 3 (rad/s, > 0, default 5)")
    parser.add_argument("--no-proof", action="store_true", help="skip the exact (sympy) proof of Property 2")
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")


def _build(name: str):
    import plant

    if name.startswith("robot:"):
        return plant.derive_model(plant.robot(name[len("robot:"):]))
    if name.startswith("urdf:"):
        return plant.derive_model(plant.from_urdf(name[len("urdf:"):]))
    from plant.examples import example_arm
    from plant.printed import printed_model

    if name in ("tip", "rod"):
        return plant.paper_arm(name)
    if name == "printed":
        return printed_model()
    return plant.derive_model(example_arm(int(name[1:]), "rod"))


def _table(reports, expected) -> str:
    from plant.properties import PROOF_METHOD

    r0 = reports[0][1]
    lines = [
        "Properties 1-3 (eqs. (2)-(4)); workspace q uniform in [-pi, pi]^n (spatial arms: within their joint "
        "limits), |qd_i| <= "
        f"{r0.property3.qd_max:g} rad/s, seed {r0.property1.seed}, {r0.property1.samples} samples "
        f"(Properties 1, 3), K = {r0.property2.K} (Property 2)",
        "g1, g2: extreme eigenvalues of M over the sample; C_k = max ||C qd|| / ||qd||^2, "
        "G_k = max ||G||, F_k = max ||F|| over the sample",
        "",
        f"{'model':<30} {'n':>2}  {'M = M^T':<8} {'M > 0':<6} {'g1':>9} {'g2':>8}  "
        f"{'Property 2':<18} {'max|xNx|':>9}  {'C_k':>7} {'G_k':>7} {'F_k':>6}  {'as expected'}",
    ]
    for key, r in reports:
        p1, p2, p3 = r.property1, r.property2, r.property3
        ok = "yes" if expected[key] else "NO"
        lines.append(
            f"{r.model:<30} {r.n:>2}  {p1.symmetric.split()[0]:<8} {'yes' if p1.positive_definite else 'NO':<6} "
            f"{p1.g1:>9.4g} {p1.g2:>8.4g}  {p2.verdict:<18} {p2.max_abs_xT_N_x:>9.2g}  "
            f"{p3.C_k:>7.4g} {p3.G_k:>7.4g} {p3.F_k:>6.4g}  {ok}"
        )
    lines += ["", "Property 2 evidence:"]
    for key, r in reports:
        p2 = r.property2
        if p2.verdict == "PROVEN":
            how = f"PROVEN in {p2.proof_seconds:.2f} s"
            lines.append(f"  {r.model}: {how}; numerically max ||N + N^T||_F = {p2.max_norm_N_plus_NT:.2g}")
        elif p2.verdict == "FAILS":
            ce = p2.counterexample
            fmt = lambda v: "(" + ", ".join(f"{x:.4f}" for x in v) + ")"  # noqa: E731
            lines.append(f"  {r.model}: FAILS, counterexample q = {fmt(ce['q'])}, qd = {fmt(ce['qd'])}, "
                         f"x = {fmt(ce['x'])}: x^T N x = {ce['xT_N_x']:.6g}")
            entries = ", ".join(f"[{e['row']},{e['col']}] = {e['value']:.4g}" for e in ce["N_plus_NT_nonzero"])
            lines.append(f"      nonzero entries of N + N^T: {entries}")
        else:
            lines.append(f"  {r.model}: {p2.verdict}: max ||N + N^T||_F = {p2.max_norm_N_plus_NT:.2g} over K = {p2.K}; "
                         f"{p2.method}")
        for note in r.notes:
            lines.append(f"      {note}")
    lines += ["", f"PROVEN means: {PROOF_METHOD}."]
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    """Run the checks; print the table or JSON; 0 if every model is as expected."""
    from fmu_src.errors import ArnnCosimError
    from plant.properties import verify_properties

    arms = [f"robot:{r}" for r in (args.robots or [])] + [f"urdf:{u}" for u in (args.urdfs or [])]
    # a model, robot or file given twice is checked once
    names = list(dict.fromkeys((args.models or []) + arms if (args.models or arms) else MODELS))
    reports = []
    expected: dict[str, bool] = {}
    try:
        for name in names:
            model = _build(name)
            r = verify_properties(model, samples=args.samples, K=args.K, seed=args.seed, qd_max=args.qd_max,
                                  prove=not args.no_proof)
            want = MODELS[name][1] if name in MODELS else "PROVEN"
            if want == "PROVEN":
                good = r.property2.verdict in (("PROVEN",) if not args.no_proof else ("HOLDS NUMERICALLY",))
                good = good and r.property1.positive_definite
            else:
                good = r.property2.verdict == "FAILS"
            expected[name] = good
            reports.append((name, r))
    except ArnnCosimError as exc:
        print(f"arnn-cosim verify: {exc}", file=sys.stderr)
        return 2
    if args.json:
        out = [{"key": k, "expected_property2": MODELS[k][1] if k in MODELS else "PROVEN", "as_expected": expected[k],
                **r.to_dict()}
               for k, r in reports]
        print(json.dumps(out, indent=2))
    else:
        print(_table(reports, expected))
    return 0 if all(expected.values()) else 1
