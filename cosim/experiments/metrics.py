"""Tracking and effort metrics per controller run and joint.

The paper gives no table of numbers, only figures, so these metrics are the
project's own comparison.  For joint ``i`` with tracking error
``e_i = q_d,i - q_i`` (= ``z1_i``, eq. (5)) and torque ``tau_i``, sampled at
the recorded communication points ``t_0 < ... < t_K`` (uniform spacing), with
``T_tr`` the transient time (a scenario parameter, see
:mod:`cosim.experiments.scenarios`):

``rms_error``
    :math:`\\sqrt{\\frac{1}{K+1}\\sum_k e_i(t_k)^2}` over the whole run (rad).
``rms_error_after``
    The same over :math:`t_k \\ge T_{tr}` (rad).
``max_error_after``
    :math:`\\max_{t_k \\ge T_{tr}} |e_i(t_k)|` (rad).
``peak_torque``
    :math:`\\max_k |\\tau_i(t_k)|` (N m).
``effort``
    RMS torque :math:`\\sqrt{\\frac{1}{K+1}\\sum_k \\tau_i(t_k)^2}` (N m); the
    square root of the mean of the integral of :math:`\\tau^2` per unit time.
``chattering``
    Total variation per second,
    :math:`\\frac{1}{t_K - t_0}\\sum_k |\\tau_i(t_{k+1}) - \\tau_i(t_k)|` (N m/s).
    It is computed on the recorded samples, so it is the torque's total
    variation when every communication step is recorded (the torque is a
    zero-order-hold staircase, constant between communication points) and a
    lower bound otherwise; the recording stride is stored with the metrics.

A diverged run gets its metrics over the rows before divergence, with the
``diverged`` flag set, so a table never silently compares a partial run
with a complete one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from cosim.results.result import SimulationResult, qualified

#: metric name -> (column header, unit) in the printed table
METRIC_COLUMNS: dict[str, tuple[str, str]] = {
    "rms_error": ("RMS e", "rad"),
    "rms_error_after": ("RMS e (t>=T_tr)", "rad"),
    "max_error_after": ("max|e| (t>=T_tr)", "rad"),
    "peak_torque": ("peak|tau|", "N m"),
    "effort": ("RMS tau", "N m"),
    "chattering": ("TV(tau)/s", "N m/s"),
}


@dataclass(frozen=True)
class JointMetrics:
    """The metrics of one joint of one run (see the module docstring for definitions)."""

    run: str
    joint: int
    rms_error: float
    rms_error_after: float
    max_error_after: float
    peak_torque: float
    effort: float
    chattering: float
    transient: float
    diverged: bool
    t_last: float
    diverged_at: float | None = None


def tracking_error(result: SimulationResult, joint: int, plant: str = "plant", controller: str = "controller") -> np.ndarray:
    """``e_i = q_d,i - q_i`` (rad), eq. (5): from the controller's ``q_d[i]`` and the plant's ``q[i]``.

    Falls back to the controller's ``z1[i]`` (the same quantity) if ``q_d[i]`` was not recorded.
    """
    qd_name = qualified(controller, f"q_d[{joint}]")
    if qd_name in result:
        return result[qd_name] - result[qualified(plant, f"q[{joint}]")]
    return result[qualified(controller, f"z1[{joint}]")]


def joint_metrics(
    result: SimulationResult,
    run: str,
    joint: int,
    transient: float,
    plant: str = "plant",
    controller: str = "controller",
) -> JointMetrics:
    """The metrics of ``joint`` (1-based) in ``result``."""
    t = result.time
    if len(t) < 2:
        nan = float("nan")
        return JointMetrics(run, joint, nan, nan, nan, nan, nan, nan, transient, result.diverged,
                            float(t[-1]) if len(t) else nan, _diverged_at(result))
    e = tracking_error(result, joint, plant, controller)
    tau = result[qualified(controller, f"tau[{joint}]")]
    after = t >= transient - 1e-12
    e_after = e[after]
    return JointMetrics(
        run=run,
        joint=joint,
        rms_error=float(np.sqrt(np.mean(e**2))),
        rms_error_after=float(np.sqrt(np.mean(e_after**2))) if e_after.size else float("nan"),
        max_error_after=float(np.max(np.abs(e_after))) if e_after.size else float("nan"),
        peak_torque=float(np.max(np.abs(tau))),
        effort=float(np.sqrt(np.mean(tau**2))),
        chattering=float(np.sum(np.abs(np.diff(tau))) / (t[-1] - t[0])),
        transient=transient,
        diverged=result.diverged,
        t_last=float(t[-1]),
        diverged_at=_diverged_at(result),
    )


def _diverged_at(result: SimulationResult) -> float | None:
    return None if result.divergence is None else float(result.divergence.time)


def run_metrics(
    result: SimulationResult, run: str, n_joints: int, transient: float,
    plant: str = "plant", controller: str = "controller",
) -> list[JointMetrics]:
    """The metrics of every joint of one run."""
    return [joint_metrics(result, run, i, transient, plant, controller) for i in range(1, n_joints + 1)]


def format_table(rows: Sequence[JointMetrics]) -> str:
    """A fixed-width text table, one line per run and joint."""
    head = ["run", "joint"] + [f"{h} [{u}]" for h, u in METRIC_COLUMNS.values()]
    body = []
    for r in rows:
        label = r.run + (f" (DIVERGED at t={r.diverged_at:.4g} s)" if r.diverged else "")
        body.append([label, str(r.joint)] + [f"{getattr(r, k):.4g}" for k in METRIC_COLUMNS])
    widths = [max(len(x) for x in col) for col in zip(head, *body)]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    out = [line(head), line(["-" * w for w in widths])]
    out += [line(b) for b in body]
    return "\n".join(out)


def metrics_json(rows: Sequence[JointMetrics]) -> list[Mapping[str, object]]:
    """Rows as JSON-ready dicts (NaN as ``None``)."""
    out = []
    for r in rows:
        d = asdict(r)
        out.append({k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()})
    return out
