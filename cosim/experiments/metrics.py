"""Tracking and effort metrics per controller run and joint.

The paper gives no table of numbers, only figures, so these metrics are the project's own
comparison.  For joint ``i`` with tracking error ``e_i = q_d,i - q_i`` (= ``z1_i``, eq. (5)) and
torque ``tau_i``, with ``T_tr`` the transient time and ``e_band`` the convergence band (scenario
parameters, see :mod:`cosim.experiments.scenarios`).  The errors come from the recorded samples
(1 ms apart in the scenarios, fine for a signal that changes on the time scale of the
trajectory); the torques from *every* communication step, which the master summarises while it
runs (:func:`cosim.master.stepper.window_stats`), so that sample-rate chattering and a
start-up spike between two recorded samples are seen:

``rms_error``
    :math:`\\sqrt{\\frac{1}{K+1}\\sum_k e_i(t_k)^2}` over the whole run (rad).
``rms_error_after``
    The same over :math:`t_k \\ge T_{tr}` (rad).
``max_error_after``
    :math:`\\max_{t_k \\ge T_{tr}} |e_i(t_k)|` (rad).
``convergence_time``
    The first recorded :math:`t_c` after which the error stays in the band:
    :math:`|e_i(t_k)| \\le e_{band}` for every :math:`t_k \\ge t_c` (s); undefined (empty,
    ``null``) when the last sample is outside the band (:func:`convergence_time`).
``peak_torque``
    :math:`\\max |\\tau_i|` over the whole run, every step: the start-up peak when it is the
    largest (N m).
``peak_torque_after``, ``rms_torque_after``
    :math:`\\max |\\tau_i|` and the RMS of :math:`\\tau_i` over every step with
    :math:`t \\ge T_{tr}` (N m).
``chattering_after``
    Total variation per second of the torque over every step after the transient,
    :math:`\\frac{1}{t_K - T_{tr}}\\sum_{t_k > T_{tr}} |\\tau_i(t_k) - \\tau_i(t_{k-1})|`
    (N m/s): the torque is a zero-order-hold staircase, so this is its exact total variation
    (:func:`chattering`); a square wave of amplitude :math:`A` and frequency :math:`f` gives
    :math:`4 A f`.

``sampled`` says where the torque metrics come from: ``"every step"``, or ``"recorded"`` for a
result without the master's window statistics (then they are lower bounds).  A diverged run
gets its metrics over the rows before divergence, with the ``diverged`` flag set, so a table
never silently compares a partial run with a complete one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from cosim.experiments.text import widest, wrap
from cosim.results.result import SimulationResult, qualified

#: metric name -> (column header, unit) in the printed table
METRIC_COLUMNS: dict[str, tuple[str, str]] = {
    "rms_error": ("RMS e", "rad"),
    "rms_error_after": ("RMS e (t>=T_tr)", "rad"),
    "max_error_after": ("max|e| (t>=T_tr)", "rad"),
    "convergence_time": ("t_conv", "s"),
    "peak_torque": ("peak|tau|", "N m"),
    "peak_torque_after": ("peak|tau| (t>=T_tr)", "N m"),
    "rms_torque_after": ("RMS tau (t>=T_tr)", "N m"),
    "chattering_after": ("TV(tau)/s (t>=T_tr)", "N m/s"),
}


@dataclass(frozen=True)
class JointMetrics:
    """The metrics of one joint of one run (see the module docstring for definitions)."""

    run: str
    joint: int
    rms_error: float
    rms_error_after: float
    max_error_after: float
    convergence_time: float
    peak_torque: float
    peak_torque_after: float
    rms_torque_after: float
    chattering_after: float
    transient: float
    e_band: float
    sampled: str
    diverged: bool
    t_last: float
    diverged_at: float | None = None


def chattering(tau: np.ndarray, duration: float) -> float:
    """Total variation per second of the samples ``tau`` spanning ``duration`` seconds (N m/s)."""
    if len(tau) < 2 or not duration > 0:
        return float("nan")
    return float(np.sum(np.abs(np.diff(tau))) / duration)


def convergence_time(t: np.ndarray, e: np.ndarray, band: float) -> float:
    """The first ``t[k]`` with ``|e[j]| <= band`` for every ``j >= k``; NaN if ``|e[-1]| > band``."""
    outside = np.flatnonzero(np.abs(e) > band)
    if outside.size == 0:
        return float(t[0])
    k = outside[-1] + 1
    return float(t[k]) if k < len(t) else float("nan")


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
    e_band: float = 0.02,
) -> JointMetrics:
    """The metrics of ``joint`` (1-based) in ``result``."""
    t = result.time
    nan = float("nan")
    if len(t) < 2:
        return JointMetrics(run, joint, nan, nan, nan, nan, nan, nan, nan, nan, transient, e_band, "recorded",
                            result.diverged, float(t[-1]) if len(t) else nan, _diverged_at(result))
    e = tracking_error(result, joint, plant, controller)
    after = t >= transient - 1e-12
    e_after = e[after]
    window = result.metadata.get("window") or {}
    w = (window.get("signals") or {}).get(qualified(plant, f"tau[{joint}]"))
    if w is not None and window.get("n_samples", 0) > 1 and window.get("t_from") is not None \
            and abs(window["t_from"] - transient) <= 1e-9 + result.metadata.get("h", 0.0):
        sampled = "every step"
        peak = w["max_abs_run"]
        peak_after, rms_after = w["max_abs"], w["rms"]
        chat = w["total_variation"] / (float(t[-1]) - window["t_from"]) if t[-1] > window["t_from"] else nan
    else:
        sampled = "recorded"
        tau = result[qualified(controller, f"tau[{joint}]")]
        tau_after = tau[after]
        peak = float(np.max(np.abs(tau)))
        peak_after = float(np.max(np.abs(tau_after))) if tau_after.size else nan
        rms_after = float(np.sqrt(np.mean(tau_after**2))) if tau_after.size else nan
        chat = chattering(tau_after, float(t[after][-1] - t[after][0])) if tau_after.size > 1 else nan
    return JointMetrics(
        run=run,
        joint=joint,
        rms_error=float(np.sqrt(np.mean(e**2))),
        rms_error_after=float(np.sqrt(np.mean(e_after**2))) if e_after.size else nan,
        max_error_after=float(np.max(np.abs(e_after))) if e_after.size else nan,
        convergence_time=convergence_time(t, e, e_band),
        peak_torque=float(peak),
        peak_torque_after=_num(peak_after),
        rms_torque_after=_num(rms_after),
        chattering_after=_num(chat),
        transient=transient,
        e_band=e_band,
        sampled=sampled,
        diverged=result.diverged,
        t_last=float(t[-1]),
        diverged_at=_diverged_at(result),
    )


def _num(x) -> float:
    return float("nan") if x is None else float(x)


def _diverged_at(result: SimulationResult) -> float | None:
    return None if result.divergence is None else float(result.divergence.time)


def run_metrics(
    result: SimulationResult, run: str, n_joints: int, transient: float,
    plant: str = "plant", controller: str = "controller", e_band: float = 0.02,
) -> list[JointMetrics]:
    """The metrics of every joint of one run."""
    return [joint_metrics(result, run, i, transient, plant, controller, e_band) for i in range(1, n_joints + 1)]


def format_table(rows: Sequence[JointMetrics], width: int | None = None) -> str:
    """The metrics as a fixed-width text table.

    One line per run and joint, one column per metric (the layout of ``metrics.txt``), when
    ``width`` is ``None`` or that table fits in it; else one block per run, one line per metric
    and one column per joint (the joints in groups that fit), about 60 characters for 3 joints.
    """
    wide = _wide_table(rows)
    if width is None or widest(wide) <= width:
        return wide
    return "\n\n".join(_run_block(label, ms, width) for label, ms in _by_run(rows).items())


def _run_label(r: JointMetrics) -> str:
    return r.run + (f" (DIVERGED at t={r.diverged_at:.4g} s)" if r.diverged else "")


def _wide_table(rows: Sequence[JointMetrics]) -> str:
    head = ["run", "joint"] + [f"{h} [{u}]" for h, u in METRIC_COLUMNS.values()]
    body = [[_run_label(r), str(r.joint)] + [_cell(getattr(r, k)) for k in METRIC_COLUMNS] for r in rows]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    out = [line(head), line(["-" * w for w in widths])]
    out += [line(b) for b in body]
    return "\n".join(out)


def _by_run(rows: Sequence[JointMetrics]) -> dict[str, list[JointMetrics]]:
    out: dict[str, list[JointMetrics]] = {}
    for r in rows:
        out.setdefault(_run_label(r), []).append(r)
    return out


def _run_block(label: str, ms: Sequence[JointMetrics], width: int) -> str:
    """One run: a line per metric, a column per joint, the joints in groups of at most ``width``."""
    names = [f"{h} [{u}]" for h, u in METRIC_COLUMNS.values()]
    key = max(len(n) for n in names) + 2
    cells = [[_cell(getattr(m, k)) for k in METRIC_COLUMNS] for m in ms]
    col = max([len(f"joint {m.joint}") for m in ms] + [len(c) for cs in cells for c in cs]) + 2
    per = max(1, (width - key) // col)
    lines = [wrap(label, width)]
    for first in range(0, len(ms), per):
        group = range(first, min(len(ms), first + per))
        lines.append(" " * key + "".join(f"joint {ms[j].joint}".rjust(col) for j in group))
        lines += [f"  {name}".ljust(key) + "".join(cells[j][i].rjust(col) for j in group)
                  for i, name in enumerate(names)]
    return "\n".join(lines)


def _cell(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else "-"


def metrics_json(rows: Sequence[JointMetrics]) -> list[Mapping[str, object]]:
    """Rows as JSON-ready dicts (NaN as ``None``)."""
    out = []
    for r in rows:
        d = asdict(r)
        out.append({k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in d.items()})
    return out
