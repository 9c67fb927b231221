"""The verdict of one run: five named criteria, each reported, and the rule that combines them.

This module is the one definition of "stable" of the project: the step-size study
(:mod:`cosim.studies.sweep`), the benchmarks and the documentation all call :func:`judge` (or
read the columns it fills).  A run is judged after its settle time (:meth:`Thresholds.settle_time`)
with the tracking error ``e_i = q_d,i - q_i`` (``z1``, eq. (5)) of every joint ``i``.

The settle time
---------------
``t_settle`` (default 1 s: the start-up transient, 5e4 N m in the paper ARNN's first
millisecond, is over), and for a loop whose reference is blended in from the start state
(``blend_time = T_b > 0``, :func:`controller.trajectory.blended_trajectory`; the servo ARNN's
1.5 s) ``max(t_settle, T_b)``: before ``T_b`` the controller by design tracks the blend
``q_d + beta(t) (e_p + e_v t)``, not the paper's trajectory, so an error to ``q_d`` there (0.048 rad
at 1.4 s for the servo ARNN at its 1 ms design step) is the blend's, not a loss of tracking.
Every criterion below is judged from that time on; it is reported with the verdict
(:attr:`Verdict.t_settle`, the row's column ``t_settle``).  In the criteria, ``t_settle`` means
that settle time.

The criteria, in the order the rule reads them
----------------------------------------------
``finite``
    The run reached ``t_stop``: the master did not stop it because a value became non-finite,
    exceeded the divergence bound, or an FMU rejected a step.  Value: the time it stopped.
``torque``
    After ``t_settle`` every joint torque stays within its bound at *every* step (the master's
    window statistics count every communication point, not only the recorded rows):
    ``max |tau_i| <= bound_i``.  The bound is ``tau_max`` (default 1e3 N m: above anything the
    paper's trajectory needs after the start-up, tens of N m, and far below what a loop past its
    limit commands) for a loop without actuator limits, and the actuator limit ``L_i`` itself for
    a saturated loop (:func:`actuator_limits`), where an absolute number could never trip behind
    a 20 N m saturation.  Value: ``max_i max |tau_i| / bound_i``; threshold 1.
``saturation``
    Only for a saturated loop: the fraction of the communication points after ``t_settle`` at
    which the torque sits at its actuator limit, ``|tau_i| >= L_i`` (the clip returns ``L_i``
    itself, so the comparison is exact), worst joint, is at most ``saturation_tolerance``
    (default 0.01).  A loop that rides its limits, switching between them, is not tracking, however
    bounded it stays; a brief touch (a disturbance peak, a payload step) stays below 1 %.
    Counted at every step when the master counted (``stats_limits``), else over the recorded rows.
``tracking``
    ``max_i max_{t >= t_settle} |e_i(t)| <= e_tol`` over the *whole* rest of the run, at the
    recorded instants (default 0.05 rad: five times the largest error the ARNN keeps after its
    transient).  Value: that maximum (rad).
``growth``
    No growing envelope: with the time after ``t_settle`` cut in quarters, the largest ``|e|`` of
    the last quarter is not above ``growth`` (default 2) times that of the second quarter, unless
    it is below ``e_tol / 2`` (a steady error that merely varies with the trajectory and the
    disturbance stays below that).  This catches the slow limit cycle just above a limit, still
    inside ``e_tol`` at the end of a finite run.  Value: the ratio of the two maxima.

The rule
--------
A run is **stable** when every criterion that applies holds.  Its verdict label is ``"stable"``,
or the first criterion that fails, in the order above: ``"diverged"``, ``"excessive-torque"``,
``"saturated"``, ``"tracking-lost"``, ``"growing-oscillation"``; the other failing criteria are
listed beside it (:attr:`Verdict.failed`).  A run that did not reach ``t_stop`` is judged on
``finite`` alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from cosim.studies.errors import SweepError

#: The criteria in the order the rule reads them, and the verdict label of each one failing.
CRITERIA = ("finite", "torque", "saturation", "tracking", "growth")
LABELS = {"finite": "diverged", "torque": "excessive-torque", "saturation": "saturated",
          "tracking": "tracking-lost", "growth": "growing-oscillation"}
#: Every verdict label (``"error"``: the run itself failed, see :mod:`cosim.studies.runner`).
VERDICTS = ("stable", "growing-oscillation", "tracking-lost", "saturated", "excessive-torque", "diverged", "error")


@dataclass(frozen=True)
class Thresholds:
    """The numbers of the criteria (module docstring for each default and why).

    Parameters
    ----------
    e_tol
        Tracking-error tolerance (rad) after ``t_settle``.
    t_settle
        Start (s) of everything judged: torque, saturation, tracking and growth; for a loop whose
        reference is blended in, its blend's end if later (:meth:`settle_time`).
    tau_max
        Torque bound (N m) of a loop without actuator limits.
    saturation_tolerance
        Largest fraction of the points after ``t_settle`` at an actuator limit, in [0, 1).
    growth
        Growth factor of the envelope check, > 1.
    """

    e_tol: float = 0.05
    t_settle: float = 1.0
    tau_max: float = 1e3
    saturation_tolerance: float = 0.01
    growth: float = 2.0

    def __post_init__(self) -> None:
        checks = (("e_tol", 0.0, True, None), ("t_settle", 0.0, False, None), ("tau_max", 0.0, True, None),
                  ("saturation_tolerance", 0.0, False, 1.0), ("growth", 1.0, True, None))
        for name, lower, strict, upper in checks:
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and (
                v > lower if strict else v >= lower) and (upper is None or v < upper)
            if not ok:
                bound = f"{'>' if strict else '>='} {lower:g}" + (f" and < {upper:g}" if upper is not None else "")
                raise SweepError(f"verdict setting {name} = {v!r} must be a finite number {bound}")

    def settle_time(self, blend_time: float = 0.0) -> float:
        """The start (s) of what is judged for a loop whose reference is blended in over
        ``blend_time`` s (0: none): ``max(t_settle, blend_time)`` (module docstring)."""
        if not (isinstance(blend_time, (int, float)) and not isinstance(blend_time, bool)
                and math.isfinite(blend_time) and blend_time >= 0):
            raise SweepError(f"blend_time = {blend_time!r} must be a finite number >= 0 s (0: no blend-in)")
        return max(float(self.t_settle), float(blend_time))

    def to_json(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in ("e_tol", "t_settle", "tau_max", "saturation_tolerance",
                                                       "growth")}


@dataclass(frozen=True)
class Criterion:
    """One criterion of one run: whether it holds, the measured value and its threshold.

    ``applies=False``: not judged for this run (``saturation`` without actuator limits, anything
    but ``finite`` for a run that stopped early); it then counts as holding.
    """

    name: str
    passed: bool
    value: float | None = None
    threshold: float | None = None
    applies: bool = True


@dataclass(frozen=True)
class Verdict:
    """The criteria of one run and what the rule makes of them (module docstring)."""

    criteria: tuple[Criterion, ...]
    t_diverged: float | None = None
    #: The settle time (s) the criteria were judged from (:meth:`Thresholds.settle_time`).
    t_settle: float | None = None

    @property
    def failed(self) -> tuple[str, ...]:
        """The names of the criteria that apply and fail, in the rule's order."""
        return tuple(c.name for c in self.criteria if c.applies and not c.passed)

    @property
    def stable(self) -> bool:
        return not self.failed

    @property
    def label(self) -> str:
        return LABELS[self.failed[0]] if self.failed else "stable"

    def __getitem__(self, name: str) -> Criterion:
        return next(c for c in self.criteria if c.name == name)

    def columns(self) -> dict[str, object]:
        """The row's columns of this verdict: label, failing criteria, and each criterion's value."""
        value = {c.name: (c.value if c.applies else None) for c in self.criteria}
        return {"verdict": self.label, "failed": " ".join(self.failed), "t_settle": self.t_settle,
                "t_diverged": self.t_diverged,
                "torque_ratio": value["torque"], "time_at_limit": value["saturation"],
                "error_after": value["tracking"], "envelope_growth": value["growth"]}


def actuator_limits(controller_values: Mapping[str, float], n_joints: int) -> tuple[float, ...] | None:
    """The per-joint actuator limits ``L_i`` of a controller's parameter values, or ``None``.

    A controller saturates its torque when its ``saturation`` switch is on (the servo variants:
    ``|tau_i| <= tau_max[i]``, :func:`controller.techniques.saturate`) or its ``tau_limit`` is
    positive (every controller: ``|tau_i| <= tau_limit``); with both, the smaller bound.
    """
    limits = [math.inf] * n_joints
    if float(controller_values.get("saturation", 0.0)) > 0:
        for i in range(n_joints):
            limits[i] = min(limits[i], float(controller_values.get(f"tau_max[{i + 1}]", math.inf)))
    tau_limit = float(controller_values.get("tau_limit", 0.0))
    if tau_limit > 0:
        limits = [min(x, tau_limit) for x in limits]
    return tuple(limits) if all(math.isfinite(x) for x in limits) else None


def blend_in_time(controller_values: Mapping[str, float]) -> float:
    """The time (s) over which a controller's parameter values blend its reference in from the
    start state: their ``blend_time`` (:func:`controller.trajectory.blended_trajectory`), 0 without."""
    return float(controller_values.get("blend_time", 0.0))


def judge(result, n_joints: int, thresholds: Thresholds = Thresholds(),
          limits: Sequence[float] | None = None, blend_time: float = 0.0) -> Verdict:
    """The :class:`Verdict` of ``result`` (a :class:`~cosim.results.result.SimulationResult`).

    ``limits``: the loop's actuator limits (:func:`actuator_limits`), ``None`` for a loop without.
    ``blend_time``: the loop's reference blend-in (:func:`blend_in_time`, 0: none); everything is
    judged from ``thresholds.settle_time(blend_time)`` on (module docstring).
    The result must hold ``controller.q_d[i]`` and ``plant.q[i]`` (or ``controller.z1[i]``), and the
    torque as ``plant.tau[i]`` or ``controller.tau[i]``; the master's window statistics from
    settle time on (``stats_from``, and ``stats_limits`` at the limits) make the torque and
    saturation criteria count every step.
    """
    th = thresholds
    settle = th.settle_time(blend_time)
    t = result.time
    if result.diverged or len(t) < 2:
        when = float(result.divergence.time) if result.diverged else (float(t[-1]) if len(t) else 0.0)
        rest = [Criterion(name, True, applies=False) for name in CRITERIA[1:]]
        return Verdict((Criterion("finite", False, when), *rest), when, settle)
    t0, t_end = float(t[0]), float(t[-1])
    start = min(t_end, t0 + settle)
    after = t >= start - 1e-12
    e = np.max(np.abs(np.column_stack([_error(result, i) for i in range(1, n_joints + 1)])), axis=1)
    return Verdict((Criterion("finite", True, None),
                    _torque(result, n_joints, th, limits, start, after),
                    _saturation(result, n_joints, th, limits, start, after),
                    _tracking(e, after, th),
                    _growth(t, e, start, t_end, th)), None, settle)


def _error(result, i: int) -> np.ndarray:
    if f"controller.q_d[{i}]" in result:
        return result[f"controller.q_d[{i}]"] - result[f"plant.q[{i}]"]
    return result[f"controller.z1[{i}]"]


def _window(result, n_joints: int, start: float) -> dict | None:
    """The master's every-step statistics of the torques from ``start`` on, if it kept them.

    Used when the window starts at or before ``start`` or at the first communication point after
    it (``t_from < start + h``: the master starts it at the first point ``t_k >= stats_from``, and a
    settle time such as 1.5 s is rarely a multiple of ``h``), so it counts the same points as the
    recorded rows at and after ``start``, every one of them; else the recorded rows are read.
    """
    window = result.metadata.get("window") or {}
    signals = window.get("signals") or {}
    t_from = window.get("t_from")
    h = result.metadata.get("h")
    slack = float(h) if isinstance(h, (int, float)) and h > 0 else 0.0
    names = [f"plant.tau[{i}]" for i in range(1, n_joints + 1)]
    if t_from is not None and t_from <= start + max(slack * (1 - 1e-9), 1e-9) and all(n in signals for n in names):
        return {"n_samples": window.get("n_samples", 0), "signals": [signals[n] for n in names]}
    return None


def _recorded_torque(result, i: int) -> np.ndarray:
    for name in (f"plant.tau[{i}]", f"controller.tau[{i}]"):
        if name in result:
            return result[name]
    raise SweepError(f"the verdict needs the torque of joint {i}: record plant.tau[{i}] or controller.tau[{i}]")


def _torque(result, n_joints, th: Thresholds, limits, start: float, after) -> Criterion:
    bounds = list(limits) if limits is not None else [th.tau_max] * n_joints
    window = _window(result, n_joints, start)
    if window is not None:
        peaks = [s["max_abs"] or 0.0 for s in window["signals"]]
    else:
        peaks = [float(np.max(np.abs(_recorded_torque(result, i)[after]))) if after.any() else 0.0
                 for i in range(1, n_joints + 1)]
    ratio = max(p / b for p, b in zip(peaks, bounds))
    return Criterion("torque", ratio <= 1.0, ratio, 1.0)


def _saturation(result, n_joints, th: Thresholds, limits, start: float, after) -> Criterion:
    if limits is None:
        return Criterion("saturation", True, None, th.saturation_tolerance, applies=False)
    window = _window(result, n_joints, start)
    if window is not None and window["n_samples"] and all("at_limit" in s for s in window["signals"]):
        fraction = max(s["at_limit"] for s in window["signals"]) / window["n_samples"]
    elif after.any():
        fraction = max(float(np.mean(np.abs(_recorded_torque(result, i)[after]) >= lim))
                       for i, lim in zip(range(1, n_joints + 1), limits))
    else:
        fraction = 0.0
    return Criterion("saturation", fraction <= th.saturation_tolerance, fraction, th.saturation_tolerance)


def _tracking(e: np.ndarray, after, th: Thresholds) -> Criterion:
    worst = float(np.max(e[after])) if after.any() else 0.0
    return Criterion("tracking", worst <= th.e_tol, worst, th.e_tol)


def _growth(t: np.ndarray, e: np.ndarray, start: float, t_end: float, th: Thresholds) -> Criterion:
    span = t_end - start
    q2 = (t >= start + 0.25 * span - 1e-12) & (t < start + 0.5 * span - 1e-12)
    q4 = t >= start + 0.75 * span - 1e-12
    if not (q2.any() and q4.any()):
        return Criterion("growth", True, None, th.growth)
    e2, e4 = float(np.max(e[q2])), float(np.max(e[q4]))
    grows = e4 > th.e_tol / 2 and e4 > th.growth * e2
    return Criterion("growth", not grows, e4 / e2 if e2 > 0 else None, th.growth)
