"""Stability of the sampled loop: a run's verdict, the boundary search, and the linearised prediction.

Verdict of one run (:func:`classify`), in this order
----------------------------------------------------
``"diverged"``
    The master stopped the run: a value became non-finite or exceeded the
    divergence bound, or an FMU rejected a step (``t_diverged`` says when).
``"excessive-torque"``
    After ``t_settle`` (1 s) some joint torque exceeds ``tau_max`` (1e3 N m) at some step
    (every step counts: the master's window statistics, not the recorded rows): the loop is
    fighting itself, whatever the tracking error says.
``"bounded-oscillation"``
    The run reached ``t_stop`` but the tracking error ``|e_i| = |q_d,i - q_i|``
    over the last quarter of the run exceeds ``e_tol`` (default 0.05 rad): it neither blew up
    nor settled, which is what a sampled loop does past its limit when a
    torque limit or the adaptation keeps it bounded.
``"growing-oscillation"``
    The error is still inside ``e_tol`` but its envelope grows: the largest ``|e|`` over the
    last quarter of the time after ``t_settle`` is more than ``growth`` (2) times that of the
    second quarter, and above ``e_tol / 2`` (a steady tracking error that merely varies with
    the trajectory and the disturbance stays below that).  This is the slow limit cycle just
    above the true boundary, which a short run would call stable.
``"stable"``
    Otherwise.

Only ``"stable"`` counts as stable in the boundary search, whose runs last 10 s by default
(:data:`cosim.studies.sweep.DEFAULT_BOUNDARY_T_STOP`), so that a slow limit cycle has grown
into one of the criteria above.

Boundary search (:func:`initial_bracket`, :meth:`Bracket.next_step`)
--------------------------------------------------------------------
On the grid (ascending ``h``), the *first* non-stable step is the upper end
``h_hi`` of the bracket and the largest stable step below it the lower end
``h_lo``; stable steps above ``h_hi`` are reported as a non-monotone region
(the search does not pretend the stable set is an interval).  The bracket is
then halved geometrically, ``h = sqrt(h_lo h_hi)``, one run per round,
until ``h_hi / h_lo - 1 <= rtol``: the true limit ``h*`` (where the verdict
changes) lies in ``[h_lo, h_hi]``, a relative width ``rtol``.

Linearised prediction (:func:`sampled_loop_matrix`, :func:`predicted_limit`)
----------------------------------------------------------------------------
Freeze ``M`` at a pose ``q``, drop ``C``, ``G``, friction and the
disturbance (they do not act on the error's fast modes, or are bounded), and
write both laws as ``tau = -K_p q - K_d qd + (terms of t only)``:

PD, ``tau = L2 z2 + z1`` with ``z2 = z1' + L1 z1``:
    ``K_p = L1 L2 + 1``, ``K_d = L2`` (diagonal).
exact backstepping, law (18): ``tau = M alpha1' + ... + L2 z2 + z1``:
    with ``alpha1' = q_d'' + L1 (q_d' - qd)``: ``K_p = L1 L2 + 1``, ``K_d = L2 + M L1``.

The plant is a double integrator ``q'' = M^{-1} tau`` under a zero-order
hold; its exact discretisation over one step ``h`` is

.. math::

    x_{k+1} = A_d x_k + B_d u_k, \\quad
    A_d = \\begin{pmatrix} I & hI \\\\ 0 & I \\end{pmatrix}, \\quad
    B_d = \\begin{pmatrix} \\tfrac{h^2}{2} M^{-1} \\\\ h M^{-1} \\end{pmatrix}

(the plant FMU's RK4 is exact on it: the solution is quadratic in time).
Gauss-Seidel: ``u_k = -K x_k``, loop matrix ``A_d - B_d K``.  Jacobi: the
plant gets the torque computed from the previous sample, ``u_k = -K x_{k-1}``,
loop matrix ``[[A_d, -B_d K], [I, 0]]`` on ``(x_k, x_{k-1})``.  The loop is
stable at ``h`` when the spectral radius is below 1; the predicted limit is
the smallest ``h`` where it reaches 1, minimised over the poses along the
trajectory.

Closed form (Gauss-Seidel, one mode ``a`` = an eigenvalue of ``M^-1``,
``k_p = a K_p``, ``k_d = a K_d``), :func:`gauss_seidel_limit`: the
characteristic polynomial of the 2x2 loop matrix is
``z^2 - (2 - k_d h - k_p h^2/2) z + (1 - k_d h + k_p h^2/2)``, and the Jury
conditions give

* ``1 + a_1 + a_0 = k_p h^2 > 0`` (always),
* ``1 - a_1 + a_0 = 4 - 2 k_d h > 0``, i.e. ``h < 2 / k_d`` (a root leaves
  through ``z = -1``; for PD this is ``h < 2 / (L2 lambda_max(M^-1))``),
* ``|a_0| < 1``: ``h < 2 k_d / k_p`` (a complex pair leaves through
  ``|z| = 1``) and ``2 - k_d h + k_p h^2/2 > 0`` (which holds for every
  ``h`` when ``k_d^2 < 4 k_p``; else its smaller root bounds ``h``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from cosim import registry
from cosim.studies.plan import SweepError

VERDICTS = ("stable", "growing-oscillation", "bounded-oscillation", "excessive-torque", "diverged", "error")


def classify(result, n_joints: int, recording) -> tuple[str, float | None]:
    """``(verdict, t_diverged)`` of a run (see the module docstring).

    ``recording`` is a :class:`cosim.studies.plan.Recording` (``e_tol``, ``tau_max``,
    ``t_settle``, ``growth``); a plain number is taken as ``e_tol`` with the other defaults.
    """
    if isinstance(recording, (int, float)):
        from cosim.studies.plan import Recording

        recording = Recording(e_tol=float(recording))
    if result.diverged:
        return "diverged", float(result.divergence.time)
    t = result.time
    if len(t) < 2:
        return "diverged", float(t[-1]) if len(t) else 0.0
    if _peak_torque_after(result, n_joints, recording.t_settle) > recording.tau_max:
        return "excessive-torque", None
    e = np.max(np.abs(np.column_stack([_error(result, i) for i in range(1, n_joints + 1)])), axis=1)
    t0, t_end = float(t[0]), float(t[-1])
    last = t >= t0 + 0.75 * (t_end - t0) - 1e-12
    if float(np.max(e[last])) > recording.e_tol:
        return "bounded-oscillation", None
    start = min(t_end, t0 + recording.t_settle)
    span = t_end - start
    q2 = (t >= start + 0.25 * span - 1e-12) & (t < start + 0.5 * span - 1e-12)
    q4 = t >= start + 0.75 * span - 1e-12
    if q2.any() and q4.any():
        e2, e4 = float(np.max(e[q2])), float(np.max(e[q4]))
        if e4 > recording.e_tol / 2 and e4 > recording.growth * e2:
            return "growing-oscillation", None
    return "stable", None


def _error(result, i: int) -> np.ndarray:
    if f"controller.q_d[{i}]" in result:
        return result[f"controller.q_d[{i}]"] - result[f"plant.q[{i}]"]
    return result[f"controller.z1[{i}]"]


def _peak_torque_after(result, n_joints: int, t_settle: float) -> float:
    """The largest ``|tau_i|`` after ``t_settle``: every step when the master summarised the
    torques from there on, else the recorded rows."""
    window = result.metadata.get("window") or {}
    signals = window.get("signals") or {}
    names = [f"plant.tau[{i}]" for i in range(1, n_joints + 1)]
    t_from = window.get("t_from")
    if t_from is not None and t_from <= result.time[0] + t_settle + 1e-9 and all(n in signals for n in names):
        return max(signals[n]["max_abs"] or 0.0 for n in names)
    after = result.time >= result.time[0] + t_settle - 1e-12
    peaks = [float(np.max(np.abs(result[f"controller.tau[{i}]"][after])))
             for i in range(1, n_joints + 1) if f"controller.tau[{i}]" in result and after.any()]
    return max(peaks, default=0.0)


# ---------------------------------------------------------------------------
# Boundary search
# ---------------------------------------------------------------------------


@dataclass
class Bracket:
    """The search state of one (loop, variation, scheme) group.

    ``h_lo`` is the largest step known stable below ``h_hi``, the smallest
    step known not stable; either may be ``None`` (every grid step stable,
    or none).  ``nonmonotone`` lists stable steps found above ``h_hi``.
    """

    h_lo: float | None
    h_hi: float | None
    nonmonotone: list[float] = field(default_factory=list)
    rounds: int = 0

    def width(self) -> float:
        """Relative width ``h_hi / h_lo - 1`` (inf when open)."""
        if self.h_lo is None or self.h_hi is None:
            return math.inf
        return self.h_hi / self.h_lo - 1.0

    def done(self, rtol: float) -> bool:
        return self.h_lo is None or self.h_hi is None or self.width() <= rtol

    def next_step(self) -> float:
        """The geometric midpoint ``sqrt(h_lo h_hi)``."""
        return math.sqrt(self.h_lo * self.h_hi)

    def update(self, h: float, stable: bool) -> None:
        """Shrink the bracket with the verdict at ``h`` (a point inside it)."""
        if stable:
            self.h_lo = h
        else:
            self.h_hi = h
        self.rounds += 1


def initial_bracket(hs: Sequence[float], stable: Sequence[bool]) -> Bracket:
    """The bracket from grid verdicts (any order of ``hs``); see the module docstring."""
    pairs = sorted(zip(map(float, hs), map(bool, stable)))
    if not pairs:
        raise SweepError("no grid runs to bracket the stability boundary")
    first_bad = next((k for k, (_, ok) in enumerate(pairs) if not ok), None)
    if first_bad is None:
        return Bracket(pairs[-1][0], None)
    h_hi = pairs[first_bad][0]
    h_lo = pairs[first_bad - 1][0] if first_bad > 0 else None
    above = [h for h, ok in pairs[first_bad + 1:] if ok]
    return Bracket(h_lo, h_hi, above)


# ---------------------------------------------------------------------------
# Linearised sampled loop
# ---------------------------------------------------------------------------


def gains(controller: str, L1: np.ndarray, L2: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(K_p, K_d)`` of the linearised law (see the module docstring); ``None`` for an adaptive controller."""
    L1, L2 = np.diag(np.asarray(L1, float)), np.diag(np.asarray(L2, float))
    Kp = L1 @ L2 + np.eye(len(L1))
    if controller == registry.PD.identifier:
        return Kp, L2
    if controller == registry.BACKSTEPPING.identifier:
        return Kp, L2 + M @ L1
    raise SweepError(f"no linearised prediction for {controller!r} (only PDController and BacksteppingController)")


def sampled_loop_matrix(Minv: np.ndarray, Kp: np.ndarray, Kd: np.ndarray, h, scheme: str) -> np.ndarray:
    """The loop matrix of the ZOH double integrator under ``u = -K_p q - K_d qd`` (module docstring).

    ``h`` may be an array of steps: the result is then a stack of matrices.
    """
    n = len(Minv)
    hs = np.atleast_1d(np.asarray(h, float))[:, None, None]
    I = np.eye(n)[None]
    BK_q = np.concatenate([0.5 * hs * hs * (Minv @ Kp)[None], hs * (Minv @ Kp)[None]], axis=1)  # (m, 2n, n)
    BK_qd = np.concatenate([0.5 * hs * hs * (Minv @ Kd)[None], hs * (Minv @ Kd)[None]], axis=1)
    BK = np.concatenate([BK_q, BK_qd], axis=2)  # B_d K, (m, 2n, 2n)
    Ad = np.zeros((len(hs), 2 * n, 2 * n))
    Ad[:, :n, :n] = I
    Ad[:, n:, n:] = I
    Ad[:, :n, n:] = hs * I
    if scheme == "gauss-seidel":
        A = Ad - BK
    elif scheme == "jacobi":
        A = np.zeros((len(hs), 4 * n, 4 * n))
        A[:, :2 * n, :2 * n] = Ad
        A[:, :2 * n, 2 * n:] = -BK
        A[:, 2 * n:, :2 * n] = np.eye(2 * n)[None]
    else:
        raise SweepError(f"scheme must be 'gauss-seidel' or 'jacobi', not {scheme!r}")
    return A if np.ndim(h) else A[0]


def spectral_radius(A: np.ndarray):
    """Largest eigenvalue modulus of ``A`` (or of each matrix of a stack)."""
    return np.max(np.abs(np.linalg.eigvals(A)), axis=-1)


def limit_at_pose(Minv: np.ndarray, Kp: np.ndarray, Kd: np.ndarray, scheme: str,
                  h_max: float = 1.0, rtol: float = 1e-9) -> float:
    """The smallest ``h`` where the loop's spectral radius reaches 1 (scan, then bisection).

    A log-spaced scan (100 points per decade from ``h_max 1e-8``, one
    batched eigenvalue call) finds the first unstable step, bisection
    refines it to ``rtol``.  ``inf`` if no step up to ``h_max`` is unstable.
    """
    hs = h_max * np.logspace(-8, 0, 801)
    rho = spectral_radius(sampled_loop_matrix(Minv, Kp, Kd, hs, scheme))
    bad = np.nonzero(rho >= 1.0)[0]
    if bad.size == 0:
        return math.inf
    k = int(bad[0])
    if k == 0:
        return 0.0
    lo, hi = float(hs[k - 1]), float(hs[k])
    while hi / lo - 1 > rtol:
        mid = math.sqrt(lo * hi)
        if float(spectral_radius(sampled_loop_matrix(Minv, Kp, Kd, mid, scheme))) >= 1.0:
            hi = mid
        else:
            lo = mid
    return math.sqrt(lo * hi)


def gauss_seidel_limit(k_p: float, k_d: float) -> float:
    """Closed-form Gauss-Seidel limit of one mode (module docstring): the smallest Jury bound."""
    bounds = [2.0 / k_d, 2.0 * k_d / k_p]
    disc = k_d * k_d - 4.0 * k_p
    if disc >= 0:  # 2 - k_d h + k_p h^2/2 = 0 has real roots; the smaller bounds h
        bounds.append((k_d - math.sqrt(disc)) / k_p)
    return min(bounds)


@dataclass(frozen=True)
class Prediction:
    """The linearised limit along a trajectory, and where it is tightest."""

    h_limit: float
    lambda_max_Minv: float
    q_worst: tuple[float, ...]
    n_poses: int
    closed_form: float | None


def predicted_limit(controller: str, scheme: str, M_of_q, qs: np.ndarray,
                    L1: Sequence[float], L2: Sequence[float]) -> Prediction:
    """The predicted limit along the poses ``qs``: :func:`limit_at_pose` at the hardest pose.

    ``M_of_q`` maps a pose (n,) to ``M`` (n, n).  The hardest pose is the
    one with the largest ``lambda_max(M^-1)``: with equal gains on every
    joint both laws decouple into scalar modes ``a`` = eigenvalues of
    ``M^-1`` (``k_p = a K_p``, ``k_d = a L2`` for PD and ``a L2 + L1`` for
    backstepping), and each Jury bound decreases as ``a`` grows, so that
    pose sets the limit.  ``closed_form`` is, for Gauss-Seidel with equal
    gains, :func:`gauss_seidel_limit` at that ``a``; it must equal
    ``h_limit`` (a test checks it).
    """
    qs = np.atleast_2d(np.asarray(qs, float))
    lam, Ms = [], []
    for q in qs:
        M = np.asarray(M_of_q(q), float)
        Ms.append(M)
        lam.append(float(np.max(np.linalg.eigvalsh(np.linalg.inv(0.5 * (M + M.T))))))
    k = int(np.argmax(lam))
    M = Ms[k]
    Kp, Kd = gains(controller, L1, L2, M)
    h = limit_at_pose(np.linalg.inv(M), Kp, Kd, scheme)
    closed = None
    L1a, L2a = np.asarray(L1, float), np.asarray(L2, float)
    if scheme == "gauss-seidel" and np.all(L1a == L1a[0]) and np.all(L2a == L2a[0]):
        a = lam[k]
        kp = a * (L1a[0] * L2a[0] + 1.0)
        kd = a * L2a[0] + (L1a[0] if controller == registry.BACKSTEPPING.identifier else 0.0)
        closed = gauss_seidel_limit(kp, kd)
    return Prediction(h, lam[k], tuple(map(float, qs[k])), len(qs), closed)


def mass_matrix_function(plant_values: Mapping[str, float]):
    """``q -> M(q)`` of the manipulator whose plant FMU parameters are ``plant_values``.

    Names that are not the arm's (the runtime's ``max_internal_step``) are ignored.
    """
    import plant

    model = plant.derive_model(plant.Manipulator.from_parameters(plant_values, strict=False))
    return lambda q: np.asarray(model.M(q), float)
