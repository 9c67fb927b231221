"""The predicted stability limit of a loop: one communication step, linearised along the converged trajectory.

What is linearised
    One communication step of the whole sampled loop, ``X_{k+1} = F(X_k, t_k; h)``: the exchange
    (Gauss-Seidel or Jacobi) and every model's internal RK4 steps with its inputs held, on the
    very CasADi functions the FMUs are generated from (:class:`cosim.master.reference.SampledReference`).
    ``X`` is every model's state and the inputs held from the previous exchange (under Jacobi they
    carry the extra sample of delay).  Its Jacobian ``J_k = dF/dX`` is exact (CasADi's forward
    mode), with ``h`` a symbol, so one compiled function serves every step examined.
Where
    Along the converged trajectory: the reference run for ``t_stop`` at ``h_traj``, a step of the
    grid the loop is stable at and at most 62.5 us (:func:`trajectory_step`), its states recorded
    every 0.5 ms and interpolated linearly to the points ``t_k = k h`` of the step ``h`` examined
    (the interpolation error, below 1e-6 of the states' scale, moves a linearisation point, not the
    growth it predicts).
Growth of perturbations over a window
    The growth rate ``lambda_w(h) = log rho(Phi_w) / T_w`` of the product ``Phi_w = J_{k_1 - 1}
    ... J_{k_0}`` over a window of ``T_w`` seconds, ``rho`` its spectral radius.  ``rho(Phi_w)`` is
    estimated by one step of subspace iteration on :data:`N_DIRECTIONS` directions: random
    orthonormal ``V`` carried through the window once give ``Q``, an orthonormal basis of
    ``Phi_w V`` (the dominant invariant subspace, to a factor ``|mu_3 / mu_2|`` of the product's
    eigenvalues, ``(|z_3| / |z_2|)^N`` for a constant ``J``); ``Q`` carried through the same window
    again gives the Ritz matrix ``Q^T Phi_w Q``, whose spectral radius is the estimate (the
    directions are orthonormalised every :data:`CHUNK` steps).  Not the largest singular value
    ``sigma_1(Phi_w V)``: in the state's mixed units (rad, rad/s, N m, the weights) ``sigma_1`` adds
    the transient ``log cond / T_w`` of the eigenvectors' conditioning, which on a linear loop
    moved the crossing by 2 % in ``h``; ``rho(J^N) = rho(J)^N`` has no such term.  The window is
    half the time the verdict judges, ``T_w = (t_stop - t_settle) / 2`` with ``t_settle`` the
    verdict's settle time (:meth:`cosim.studies.verdict.Thresholds.settle_time`: the end of a
    reference blend-in if later), the span over which its growth criterion compares the envelope, and :data:`WINDOW_STARTS` windows start evenly from
    ``t_settle`` to ``t_settle + T_w``; ``lambda(h)`` is the largest of them.  A perturbation
    that grows over some window of that length is one the verdict would see grow.  Shorter windows
    are dominated by the transient growth of the continuous-time loop (the adaptation's slow,
    nearly neutral modes wander by a few e-folds over a second), longer ones average the growth of
    the poses where the sampled loop is unstable with the decay elsewhere.
The predicted limit (:func:`predict`)
    The step where ``lambda(h)`` crosses 0, searched from ``h_start`` (the largest grid step at and
    below which the grid found every step stable): doubled while ``lambda < 0`` (halved while
    ``lambda >= 0``), then the bracket bisected geometrically to ``rtol``.

What it can and cannot see
--------------------------
It sees everything smooth in the step: the full ``M(q)``, ``C(q, qd)``, ``G(q)``, friction, the
adaptation laws, the command filter and the internal integration, along the trajectory the loop
actually follows.  It cannot see

* **saturation switching**: where the torque is clipped, its derivative is 0, so a saturated
  loop looks open (no feedback through the clipped joint) to the linearisation, and a loop riding
  its limits looks as stable as the clipped plant; the verdict's saturation criterion judges that;
* **the non-smooth robust terms**: ``sgn(z2)`` has derivative 0 (its chattering of amplitude
  ``eta_P`` is invisible), ``xi z2 / ||z2||`` a derivative ``xi / ||z2||`` that grows without bound
  as the tracking gets tight (a gain that is real, but bounded in effect: the term itself never
  exceeds ``xi``);
* **a start-up far from the converged trajectory**: it linearises about the converged trajectory;
  a loop whose own sampled trajectory at ``h`` departs from it (the paper ARNN's start-up, 5e4 N m
  in the first millisecond) can be unstable where the linearisation about the converged
  trajectory is not.  The windows start at ``t_settle`` for that reason: the continuous-time loop's
  own start-up transient (growth of perturbations in the first second at every ``h``) would
  otherwise hide any sampling effect.
"""

from __future__ import annotations

import hashlib
import json
import math
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.results import strict_json
from cosim.results.atomic import atomic_write_text
from cosim.studies.errors import SweepError
from cosim.studies.verdict import blend_in_time

#: Bump when what a cached prediction means changes.
PREDICTION_SCHEMA = 2

#: Directions of the subspace iteration through each window (orthonormalised every CHUNK steps).
N_DIRECTIONS = 2
#: Windows per evaluation: starting every ``T_w / (WINDOW_STARTS - 1)`` from ``t_settle``, the last ending at ``t_stop``.
WINDOW_STARTS = 5
#: Steps per compiled call of the linearised step (the QR between calls keeps the directions apart).
CHUNK = 50
#: Largest step of the converged trajectory (s); see :func:`trajectory_step`.
H_TRAJECTORY_MAX = 6.25e-5
#: Spacing of the trajectory's recorded states (s).
TRAJECTORY_SAMPLE = 5e-4
#: Factor of the search from ``h_start`` before the bisection, and its largest number of steps.
SCAN_FACTOR, SCAN_STEPS = 2.0, 8


def internal_steps_rounded(h: float, max_internal_step: float) -> int:
    """The model's internal step count at ``h`` (the FMU's, :func:`cosim.master.reference.internal_steps`)
    rounded up to a power of two.

    Each count is a compiled function; rounded, one or two of them serve a factor-2 bracket of
    ``h`` instead of one per count.  The sub-step ``dt = h / N`` stays at most the FMU's, so the
    linearised step is the FMU's own up to RK4's error at a sub-step at most half as long, which
    for the arm's modes (``omega dt <= 0.1`` at ``dt = 1e-4`` s) is of relative size 1e-7, far below
    the sampling effect the prediction measures.
    """
    from cosim.master.reference import internal_steps

    n = internal_steps(h, max_internal_step)
    return 1 << (n - 1).bit_length()


def trajectory_step(h_start: float) -> float:
    """``h_traj``: ``h_start`` (a step the loop is stable at) halved until at most
    :data:`H_TRAJECTORY_MAX`: converged to well within the states' scale over the trajectory
    (the loops converge as ``O(h)``, :mod:`cosim.studies.convergence`)."""
    h = float(h_start)
    while h > H_TRAJECTORY_MAX * (1 + 1e-9):
        h /= 2.0
    return h


@dataclass(frozen=True)
class PredictionTask:
    """Everything one prediction needs, as picklable data (sent to a worker as it is).

    ``specs`` are the models' :class:`fmu_src.spec.ModelSpec` by instance name; ``parameters`` the
    values the loop runs with, by instance; ``t_settle, t_stop`` the verdict's judged span.
    """

    key: str
    specs: Mapping[str, object]
    connections: tuple[str, ...]
    parameters: Mapping[str, Mapping[str, float]]
    scheme: str
    h_start: float
    t_settle: float
    t_stop: float
    rtol: float = 0.01
    seed: int = 0


@dataclass
class Prediction:
    """A predicted limit, the exponents it was found from, and the bracket of its crossing.

    ``h_limit`` is ``None`` when no crossing was found (``note`` says why); ``exponents`` are
    ``(h, lambda(h))`` pairs (1/s) in the order computed.
    """

    h_limit: float | None
    h_stable: float | None
    h_unstable: float | None
    h_trajectory: float | None
    window: float | None
    exponents: list[tuple[float, float]] = field(default_factory=list)
    note: str = ""
    wall_s: float = 0.0

    def to_json(self) -> dict:
        return {"h_limit": self.h_limit, "h_stable": self.h_stable, "h_unstable": self.h_unstable,
                "h_trajectory": self.h_trajectory, "window": self.window, "note": self.note,
                "exponents": [{"h": h, "lambda": lam} for h, lam in self.exponents]}

    @classmethod
    def from_json(cls, d: Mapping) -> Prediction:
        return cls(d["h_limit"], d["h_stable"], d["h_unstable"], d["h_trajectory"], d["window"],
                   [(e["h"], e["lambda"]) for e in d["exponents"]], d.get("note", ""))


def matching_specs(fmus: Mapping[str, str | Path], given: Mapping[str, object] | None = None) -> dict[str, object]:
    """``{identifier: ModelSpec}`` for the FMUs built from a spec this process has: ``given`` ones,
    else the registry's (:mod:`cosim.registry`).  A spec counts only when the FMU's GUID is that of
    the spec's hash (the packager derives one from the other), so the prediction linearises the
    very model the FMU runs."""
    from cosim import registry
    from fmu_src.package import fmu_guid, guid_of_hash, spec_hash

    out = {}
    for ident, path in fmus.items():
        spec = (given or {}).get(ident)
        if spec is None and ident in registry.MODELS:
            spec = registry.spec(ident)
        if spec is not None and fmu_guid(Path(path)) == guid_of_hash(spec_hash(spec)):
            out[ident] = spec
    return out


def prediction_task(case, specs: Mapping[str, object], h_start: float, t_stop: float, rtol: float,
                    fmu_sha: Mapping[str, str]) -> PredictionTask | None:
    """The :class:`PredictionTask` of a study's group (``case``: one of its runs), or ``None`` when a
    model of the loop has no matching spec (:func:`matching_specs`)."""
    members = case.loop.members()
    if any(ident not in specs for ident in members.values()):
        return None
    params = case.parameters()
    if case.variation.payload:
        n = case.loop.n_joints
        starts = {v.name: v.start for v in specs[members["plant"]].parameters}
        base = params["plant"].get(f"m[{n}]", starts.get(f"m[{n}]"))
        params["plant"][f"m[{n}]"] = float(base) + case.variation.payload
    t_settle = case.recording.thresholds.settle_time(blend_in_time(params["controller"]))
    inputs = {"schema": PREDICTION_SCHEMA, "fmus": {inst: fmu_sha[ident] for inst, ident in members.items()},
              "connections": [str(c) for c in case.loop.connections()], "parameters": params,
              "scheme": case.scheme, "h_start": repr(float(h_start)), "t_settle": repr(float(t_settle)),
              "t_stop": repr(float(t_stop)), "rtol": repr(float(rtol)),
              "method": [N_DIRECTIONS, CHUNK, WINDOW_STARTS, H_TRAJECTORY_MAX, TRAJECTORY_SAMPLE, SCAN_FACTOR,
                         SCAN_STEPS]}
    key = hashlib.sha256(json.dumps(inputs, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:20]
    return PredictionTask(key, {inst: specs[ident] for inst, ident in members.items()},
                          tuple(str(c) for c in case.loop.connections()), params, case.scheme, float(h_start),
                          float(t_settle), float(t_stop), float(rtol))


class PredictionCache:
    """Predictions by task key: ``<folder>/<key>.json`` (``None``: no cache); a damaged entry is
    computed again."""

    def __init__(self, folder: str | Path | None) -> None:
        self.folder = Path(folder) if folder is not None else None

    def get(self, key: str) -> Prediction | None:
        if self.folder is None or not (self.folder / f"{key}.json").is_file():
            return None
        try:
            return Prediction.from_json(json.loads((self.folder / f"{key}.json").read_text()))
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def put(self, key: str, prediction: Prediction) -> None:
        if self.folder is not None:
            atomic_write_text(self.folder / f"{key}.json", strict_json.dumps(prediction.to_json(), indent=1))


def predict(task: PredictionTask) -> Prediction:
    """The predicted limit of ``task`` (module docstring); never raises for a loop it cannot
    predict (a diverging trajectory, a model it cannot differentiate): that is a ``note``."""
    from cosim.master.reference import SampledReference

    wall0 = _time.perf_counter()
    h_traj = trajectory_step(task.h_start)
    window = (task.t_stop - task.t_settle) / 2.0
    if not window > 0:
        raise SweepError(f"prediction: the judged span [{task.t_settle:g}, {task.t_stop:g}] s is empty")
    ref = SampledReference(task.specs, task.connections, task.parameters, jit=True)
    n_traj = math.ceil(task.t_stop / h_traj - 1e-9)
    every = max(1, round(TRAJECTORY_SAMPLE / h_traj))
    times, S, divergence = ref.trajectory(h_traj, n_traj * h_traj, task.scheme, every)
    out = Prediction(None, None, None, h_traj, window)
    if divergence is not None:
        out.note = f"the trajectory at h = {h_traj:g} s diverged at t = {divergence.time:g} s"
        return out
    growth = _Growth(ref, times, S, task, window)
    _search(growth, task, out)
    out.wall_s = _time.perf_counter() - wall0
    return out


def _search(growth: _Growth, task: PredictionTask, out: Prediction) -> None:
    """Scan by :data:`SCAN_FACTOR` from ``h_start`` to a sign change of ``lambda``, then bisect."""
    def lam(h: float) -> float:
        value = growth(h)
        out.exponents.append((h, value))
        return value

    h = task.h_start
    up = lam(h) < 0
    lo = hi = None
    for _ in range(SCAN_STEPS):
        nxt = h * SCAN_FACTOR if up else h / SCAN_FACTOR
        if (lam(nxt) < 0) != up:
            lo, hi = (h, nxt) if up else (nxt, h)
            break
        h = nxt
    if lo is None:
        side = "above" if up else "below"
        out.note = f"lambda(h) keeps its sign from {task.h_start:g} s to {h:g} s ({side}): no crossing found"
        return
    while hi / lo - 1 > task.rtol:
        mid = math.sqrt(lo * hi)
        if lam(mid) < 0:
            lo = mid
        else:
            hi = mid
    out.h_stable, out.h_unstable, out.h_limit = lo, hi, math.sqrt(lo * hi)


class _Growth:
    """``lambda(h)`` of the module docstring on one recorded trajectory."""

    def __init__(self, ref, times: np.ndarray, S: np.ndarray, task: PredictionTask, window: float) -> None:
        self.ref, self.times, self.S, self.task, self.window = ref, times, S, task, window
        self.n_states = sum(len(m.states) for m in ref.models)

    def __call__(self, h: float) -> float:
        n_internal = tuple(internal_steps_rounded(h, m.max_internal_step) for m in self.ref.models)
        loop = self.ref.tangent_function(self.task.scheme, n_internal, N_DIRECTIONS, CHUNK)
        starts = [self.task.t_settle + j * self.window / (WINDOW_STARTS - 1) for j in range(WINDOW_STARTS)]
        return max(self._window(loop, h, t_a) for t_a in starts)

    def _window(self, loop, h: float, t_a: float) -> float:
        """``lambda_w(h)`` of the window starting at ``t_a``: random directions through the window,
        then their basis again, the Ritz values of the second pass (module docstring)."""
        rng = np.random.default_rng([self.task.seed, int(round(t_a * 1e6))])
        V, _ = np.linalg.qr(rng.standard_normal((self.S.shape[0], N_DIRECTIONS)))
        Q, _, _ = self._through(loop, h, t_a, V)
        if Q is None:
            return math.inf
        Q2, M, log_scale = self._through(loop, h, t_a, Q)
        if Q2 is None:
            return math.inf
        ritz = (Q.T @ Q2) @ M  # Q^T Phi_w Q / exp(log_scale)
        rho = float(np.max(np.abs(np.linalg.eigvals(ritz))))
        if rho == 0.0:
            return -math.inf
        n_steps = max(1, int(self.window / h) // CHUNK) * CHUNK
        return (math.log(rho) + log_scale) / (n_steps * h)

    def _through(self, loop, h: float, t_a: float, V: np.ndarray):
        """``V`` (orthonormal columns) carried through the window from ``t_a``: ``(Q, M, log_scale)``
        with ``Phi_w V = Q M exp(log_scale)``, ``Q`` orthonormal; ``(None, None, None)`` when a
        direction's norm overflows."""
        k0 = math.ceil(t_a / h - 1e-9)
        n_chunks = max(1, int(self.window / h) // CHUNK)
        M, log_scale = np.eye(N_DIRECTIONS), 0.0
        for c in range(n_chunks):
            k = k0 + c * CHUNK + np.arange(CHUNK)
            X = self._points(k * h, h)
            Vn, logs = loop(V, X, (k * h).reshape(1, -1), np.full((1, CHUNK), h))
            logs = np.asarray(logs).reshape(N_DIRECTIONS, CHUNK).sum(axis=1)
            if not np.all(np.isfinite(logs)):
                return None, None, None
            Q, R = np.linalg.qr(np.asarray(Vn)[:, -N_DIRECTIONS:])  # the directions after the last step
            M = (R * np.exp(logs - logs.max())) @ M  # J_chunk V = Q R diag(exp(logs))
            scale = np.max(np.abs(M))
            M /= scale
            log_scale += logs.max() + math.log(scale)
            V = Q
        return V, M, log_scale

    def _points(self, t: np.ndarray, h: float) -> np.ndarray:
        """The linearisation points ``X_k`` at the times ``t``: states at ``t_k``, and the inputs
        held over step ``k`` (under Jacobi those set at ``t_k - h``), interpolated linearly."""
        ns = self.n_states
        lag = h if self.task.scheme == "jacobi" else 0.0
        return np.vstack([self._interp(t, slice(0, ns)), self._interp(t - lag, slice(ns, self.S.shape[0]))])

    def _interp(self, t: np.ndarray, rows: slice) -> np.ndarray:
        """``S[rows]`` at the times ``t`` (within the recorded span), linearly between records."""
        j = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2)
        w = (t - self.times[j]) / (self.times[j + 1] - self.times[j])
        S = self.S[rows]
        return S[:, j] * (1.0 - w) + S[:, j + 1] * w
