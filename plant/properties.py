"""Properties 1-3 of the paper (eqs. (2)-(4)) checked for any model exposing M, C, G, F.

Property 1 (eq. (2))
    ``M(q)`` symmetric and ``g1 |x|^2 <= x^T M(q) x <= g2 |x|^2``: symmetry is
    proved exactly (``M - M^T`` is the zero polynomial, :mod:`plant.exact_algebra`)
    or measured; ``g1, g2`` are the extreme eigenvalues over a seeded uniform
    sample of the workspace ``q in [-pi, pi]^n``.
Property 2 (eq. (3))
    ``N = M' - 2C`` with ``M' = sum_i (dM/dq_i) qd_i`` formed symbolically is
    skew-symmetric, i.e. ``N + N^T = 0``.  Verdicts:

    ``PROVEN``
        ``N + N^T`` (parameters symbolic) is the zero polynomial in exact
        rational arithmetic over the inputs and the sines and cosines of
        every trigonometric argument, treated as independent indeterminates
        (sympy polynomial ring; see :mod:`plant.exact_algebra`).
    ``HOLDS NUMERICALLY``
        Not proved, but ``max ||N + N^T||`` over K seeded random states is at
        rounding level (relative 1e-9).
    ``FAILS``
        A concrete counterexample: ``q, qd, x``, ``x^T N x`` and the nonzero
        entries of ``N + N^T``.
Property 3 (eq. (4))
    Sampled bounds ``C_k = max ||C(q, qd) qd|| / ||qd||^2`` (``C qd`` is
    quadratic in ``qd``, so directions ``qd/||qd||`` suffice), ``G_k = max ||G(q)||``,
    ``F_k = max ||F(qd)||`` over ``|qd_i| <= qd_max``.

All samples come from ``numpy.random.default_rng(seed)``; seed and counts are
part of every result.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import casadi
import numpy as np

from plant.chain import SerialChain
from plant.errors import ConfigurationError
from plant.exact_algebra import NotPolynomialError, vanishes_identically
from plant.parameters import check_value
from plant.symbolic_model import SymbolicModel

DEFAULT_SEED = 2022
DEFAULT_SAMPLES = 2000
DEFAULT_K = 1000
DEFAULT_QD_MAX = 5.0
#: relative size of ``N + N^T`` (against ``||M'|| + 2 ||C||``) below which it counts as rounding
NUMERICAL_TOLERANCE = 1e-9

PROOF_METHOD = (
    "exact: the CasADi graph of N + N^T with symbolic parameters replayed in sympy's polynomial ring "
    "over QQ, sin/cos of each distinct argument as independent indeterminates; every entry is the zero "
    "polynomial"
)


@dataclass
class Property1:
    """Symmetry and bounds of M (eq. (2))."""

    symmetric: str  # "PROVEN" | "yes (numerically)" | "NO"
    max_asymmetry: float
    positive_definite: bool
    g1: float
    g2: float
    not_pd_samples: int
    not_pd_example_q: list[float] | None
    samples: int
    seed: int


@dataclass
class Property2:
    """Skew-symmetry of N = M' - 2C (eq. (3))."""

    verdict: str  # "PROVEN" | "HOLDS NUMERICALLY" | "FAILS"
    method: str
    max_abs_xT_N_x: float
    max_norm_N_plus_NT: float
    K: int
    seed: int
    proof_seconds: float | None = None
    counterexample: dict | None = None


@dataclass
class Property3:
    """Sampled bounds on C qd, G, F (eq. (4))."""

    C_k: float
    G_k: float
    F_k: float
    qd_max: float
    samples: int
    seed: int


@dataclass
class PropertyReport:
    """Properties 1-3 of one model."""

    model: str
    n: int
    property1: Property1
    property2: Property2
    property3: Property3
    seconds: float = 0.0
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """Plain JSON-ready data."""
        return asdict(self)


def _check_model(model: object) -> SymbolicModel:
    """``model`` as a :class:`SymbolicModel`.

    Any object with ``casadi.Function`` attributes ``M(q)``, ``C(q, qd)``,
    ``G(q)`` (and optionally ``F(qd)``) is accepted: the functions are called
    on SX symbols, so their parameters enter as numbers and a proof holds for
    those values only.
    """
    if isinstance(model, SymbolicModel):
        return model
    M, C, G = (getattr(model, a, None) for a in ("M", "C", "G"))
    if not all(isinstance(f, casadi.Function) for f in (M, C, G)):
        raise ConfigurationError(
            "property checks need a model with casadi.Function attributes M(q), C(q, qd), G(q) "
            f"(plant.paper_arm(), plant.derive_model(...), plant.printed_model()), not {model!r}"
        )
    n = M.size1_in(0)
    q, qd, t, tau = casadi.SX.sym("q", n), casadi.SX.sym("qd", n), casadi.SX.sym("t"), casadi.SX.sym("tau", n)
    def sx(f: casadi.Function) -> casadi.Function:
        return f if f.is_a("SXFunction") else f.expand()

    F = getattr(model, "F", None)
    try:
        M_e, C_e, G_e = sx(M)(q), sx(C)(q, qd), sx(G)(q)
        F_e = sx(F)(qd) if isinstance(F, casadi.Function) else casadi.SX.zeros(n)
    except RuntimeError as exc:
        raise ConfigurationError(f"the model's M, C, G, F cannot be evaluated on n = {n} symbols: {exc}") from None
    return SymbolicModel(
        getattr(model, "name", type(model).__name__), q, qd, t, tau, casadi.SX.sym("p", 0), (), (),
        casadi.SX(M_e), casadi.SX(C_e), casadi.SX(G_e), casadi.SX(F_e), casadi.SX.zeros(n),
    )


def _count(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigurationError(f"{name} must be an integer >= 1, not {value!r}")
    return int(value)


def _batch(f: casadi.Function, *args: np.ndarray) -> np.ndarray:
    """Evaluate ``f`` column-wise on ``K`` samples; returns shape ``(K, rows, cols)`` of output 0."""
    K = args[0].shape[1]
    out = np.array(f.map(K)(*args))
    r, c = f.size_out(0)
    return out.reshape(r, K, c).transpose(1, 0, 2)


def workspace_text(model: SymbolicModel) -> str:
    """Where the samples of ``q`` come from, in words: uniform in ``[-pi, pi]^n``, or within the
    joint limits of a spatial chain."""
    if isinstance(getattr(model, "manipulator", None), SerialChain):
        return "q uniform within the joint limits ([-pi, pi] for a joint without)"
    return "q uniform in [-pi, pi]^n"


def _positions(model: SymbolicModel, rng: np.random.Generator, count: int) -> np.ndarray:
    """``n x count`` samples of ``q``: uniform in ``[-pi, pi]^n``, or within the joint limits of a
    spatial chain (:meth:`plant.chain.SerialChain.sample_positions`), whose prismatic joints and
    limited ranges ``[-pi, pi]`` would not describe."""
    chain = getattr(model, "manipulator", None)
    if isinstance(chain, SerialChain):
        return chain.sample_positions(rng, count).T
    return rng.uniform(-np.pi, np.pi, (model.n, count))


def _fixed(model: SymbolicModel, expr: casadi.SX, inputs: list[casadi.SX], name: str) -> casadi.Function:
    sub = casadi.substitute(expr, model.p, casadi.DM(model.p_values))
    return casadi.Function(name, inputs, [sub])


def property1(model: SymbolicModel, samples: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED) -> Property1:
    """Property 1: M symmetric, positive definite, extreme eigenvalues ``g1, g2`` over the sample."""
    model = _check_model(model)
    samples = _count("samples", samples)
    rng = np.random.default_rng(seed)
    n = model.n
    asym = casadi.Function("M_asym", [model.q, model.p], [model.M_expr - model.M_expr.T])
    try:
        proven, _ = vanishes_identically(asym)
    except NotPolynomialError:
        proven = False
    Q = _positions(model, rng, samples)
    Ms = _batch(model.M, Q)
    max_asym = float(np.max(np.abs(Ms - Ms.transpose(0, 2, 1))))
    eig = np.linalg.eigvalsh(0.5 * (Ms + Ms.transpose(0, 2, 1)))
    lo, hi = eig[:, 0], eig[:, -1]
    bad = np.flatnonzero(lo <= 0)
    symmetric = "PROVEN" if proven else ("yes (numerically)" if max_asym <= 1e-12 * np.max(np.abs(Ms)) else "NO")
    return Property1(
        symmetric=symmetric,
        max_asymmetry=max_asym,
        positive_definite=bad.size == 0,
        g1=float(lo.min()),
        g2=float(hi.max()),
        not_pd_samples=int(bad.size),
        not_pd_example_q=(Q[:, bad[np.argmin(lo[bad])]].tolist() if bad.size else None),
        samples=samples,
        seed=seed,
    )


def property2(
    model: SymbolicModel,
    K: int = DEFAULT_K,
    seed: int = DEFAULT_SEED,
    qd_max: float = DEFAULT_QD_MAX,
    prove: bool = True,
) -> Property2:
    """Property 2: verdict PROVEN / HOLDS NUMERICALLY / FAILS with its evidence (module docstring)."""
    model = _check_model(model)
    K = _count("K", K)
    qd_max = check_value("qd_max", qd_max, 0.0, None, True)
    n = model.n
    N = model.M_dot_expr - 2 * model.C_expr
    S = N + N.T
    proof_seconds = None
    proven = False
    method = "numerical only (proof not attempted)"
    if prove:
        t0 = time.perf_counter()
        try:
            f_S = casadi.Function("N_plus_NT", [model.q, model.qd, model.p], [S])
            proven, nonzero = vanishes_identically(f_S)
            method = PROOF_METHOD
            if not proven:  # second, stronger exact attempt: normal form modulo sin^2 + cos^2 = 1
                proven, nonzero = vanishes_identically(f_S, pythagorean=True)
                method = PROOF_METHOD + ", after reduction modulo sin^2 + cos^2 = 1"
            if not proven:
                method = f"exact polynomial reduction left {nonzero} nonzero entries (not a proof either way)"
        except NotPolynomialError as exc:
            method = f"exact polynomial reduction not applicable ({exc})"
        proof_seconds = time.perf_counter() - t0

    rng = np.random.default_rng(seed)
    Q = _positions(model, rng, K)
    QD = rng.uniform(-qd_max, qd_max, (n, K))
    X = rng.standard_normal((n, K))
    Nf = _fixed(model, N, [model.q, model.qd], "N")
    scale_f = _fixed(model, casadi.vertcat(casadi.norm_fro(model.M_dot_expr) + 2 * casadi.norm_fro(model.C_expr)),
                     [model.q, model.qd], "N_scale")
    Ns = _batch(Nf, Q, QD)
    Ss = Ns + Ns.transpose(0, 2, 1)
    xNx = np.einsum("ki,kij,kj->k", X.T, Ns, X.T)
    normS = np.linalg.norm(Ss, axis=(1, 2))
    scale = np.array(scale_f.map(K)(Q, QD)).ravel()
    rel = normS / np.maximum(scale, 1e-300)
    worst = int(np.argmax(np.abs(xNx)))
    result = Property2(
        verdict="PROVEN" if proven else "HOLDS NUMERICALLY",
        method=method,
        max_abs_xT_N_x=float(np.max(np.abs(xNx))),
        max_norm_N_plus_NT=float(normS.max()),
        K=K,
        seed=seed,
        proof_seconds=proof_seconds,
    )
    if not proven and float(rel.max()) > NUMERICAL_TOLERANCE:
        Sw = Ss[worst]
        tol = NUMERICAL_TOLERANCE * max(scale[worst], 1e-300)
        result.verdict = "FAILS"
        result.counterexample = {
            "q": Q[:, worst].tolist(),
            "qd": QD[:, worst].tolist(),
            "x": X[:, worst].tolist(),
            "xT_N_x": float(xNx[worst]),
            "N_plus_NT_nonzero": [
                {"row": i + 1, "col": j + 1, "value": float(Sw[i, j])}
                for i in range(n) for j in range(n) if abs(Sw[i, j]) > tol
            ],
        }
    return result


def property3(
    model: SymbolicModel, samples: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED, qd_max: float = DEFAULT_QD_MAX
) -> Property3:
    """Property 3: sampled ``C_k``, ``G_k``, ``F_k`` (module docstring)."""
    model = _check_model(model)
    samples = _count("samples", samples)
    qd_max = check_value("qd_max", qd_max, 0.0, None, True)
    rng = np.random.default_rng(seed)
    n = model.n
    Q = _positions(model, rng, samples)
    D = rng.standard_normal((n, samples))
    D /= np.linalg.norm(D, axis=0)
    QD = rng.uniform(-qd_max, qd_max, (n, samples))
    Cqd = casadi.Function("Cqd", [model.q, model.qd], [casadi.mtimes(model.C(model.q, model.qd), model.qd)])
    C_k = float(np.max(np.linalg.norm(_batch(Cqd, Q, D)[:, :, 0], axis=1)))
    G_k = float(np.max(np.linalg.norm(_batch(model.G, Q)[:, :, 0], axis=1)))
    F_k = float(np.max(np.linalg.norm(_batch(model.F, QD)[:, :, 0], axis=1)))
    return Property3(C_k=C_k, G_k=G_k, F_k=F_k, qd_max=qd_max, samples=samples, seed=seed)


def verify_properties(
    model: SymbolicModel,
    samples: int = DEFAULT_SAMPLES,
    K: int = DEFAULT_K,
    seed: int = DEFAULT_SEED,
    qd_max: float = DEFAULT_QD_MAX,
    prove: bool = True,
) -> PropertyReport:
    """Properties 1-3 of ``model`` with the stated seed and sample counts."""
    t0 = time.perf_counter()
    model = _check_model(model)
    p1 = property1(model, samples, seed)
    p2 = property2(model, K, seed, qd_max, prove)
    p3 = property3(model, samples, seed, qd_max)
    notes = []
    if not p1.positive_definite:
        q_bad = np.array(p1.not_pd_example_q)
        M_bad = np.array(model.M(q_bad))
        negative = [f"M[{i + 1},{i + 1}] = {M_bad[i, i]:.4g}" for i in range(model.n) if M_bad[i, i] < 0]
        notes.append(
            f"M is NOT positive definite: {p1.not_pd_samples} of {p1.samples} sampled q have "
            f"lambda_min(M) <= 0 (lowest {p1.g1:.4g} at q = {np.round(q_bad, 4).tolist()}"
            + (f", where {', '.join(negative)}" if negative else "") + ")"
        )
    return PropertyReport(model.name, model.n, p1, p2, p3, time.perf_counter() - t0, notes)
