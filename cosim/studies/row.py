"""One row of a step-size study's table: :class:`~cosim.studies.row.StudyRow`, what one run was, how it went, what it measured.

A row is filled in stages: the worker writes the run's outcome (status, the verdict with the
value of each criterion, :mod:`cosim.studies.verdict`, divergence, metrics per joint) and its wall time, the executor whether it came from the cache, the study the
deviation from the group's finest run and the successive difference ``e_h``.
:meth:`StudyRow.to_dict` is the row as the table files hold it: the fixed columns of
:data:`COLUMNS` and one column per joint and metric (``rms_error[1]``, ``dev_max[2]``, ...), a
field that was never set left out; :meth:`StudyRow.from_dict` reads it back (the run cache stores
rows so, with the timing of :data:`TIMING`).  The table leaves the timing out: it depends on the
machine, the number of workers and the cache, and the table must not.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace

#: The fixed columns of the table, in order.
COLUMNS = ("loop", "label", "controller", "variation", "scheme", "h", "t_stop", "phase", "status", "verdict",
           "failed", "t_settle", "error_after", "torque_ratio", "time_at_limit", "envelope_growth",
           "t_diverged", "divergence", "error", "n_steps", "steps_done", "e_successive", "key")
#: The verdict's columns (:meth:`cosim.studies.verdict.Verdict.columns`): the failing criteria, the
#: settle time the criteria were judged from (s) and the value of each criterion (``None`` where it
#: does not apply).
VERDICT_COLUMNS = ("failed", "t_settle", "error_after", "torque_ratio", "time_at_limit", "envelope_growth")
#: How a row was obtained, not what it says: its wall time (s) and whether it came from the cache.
TIMING = ("wall_s", "cached")

#: The per-joint metrics of a run, in their column order (:mod:`cosim.experiments.metrics`).
JOINT_METRICS = ("rms_error", "max_error_after", "peak_torque", "rms_torque_after")
#: The per-joint deviations from the group's finest run (:func:`cosim.studies.convergence.deviation`).
DEVIATIONS = ("dev_max", "dev_rms")


@dataclass(frozen=True)
class JointNumbers:
    """The metrics of one joint of one run: tracking error (rad) and torque (N m)."""

    rms_error: float
    max_error_after: float
    peak_torque: float
    rms_torque_after: float


@dataclass(frozen=True)
class Deviation:
    """One joint's deviation from the group's finest run: max and RMS of ``|q_h - q_ref|`` (rad)."""

    dev_max: float
    dev_rms: float


@dataclass
class StudyRow:
    """One run of a study (see the module docstring); ``None``/empty: not set for this run."""

    key: str
    loop: str
    label: str
    controller: str
    variation: str
    scheme: str
    h: float
    t_stop: float
    phase: str
    n_steps: int
    status: str = "ok"
    verdict: str = ""
    failed: str = ""
    t_settle: float | None = None
    error_after: float | None = None
    torque_ratio: float | None = None
    time_at_limit: float | None = None
    envelope_growth: float | None = None
    t_diverged: float | None = None
    divergence: str = ""
    error: str = ""
    wall_s: float = math.nan
    ignored_parameters: str | None = None
    steps_done: int | None = None
    joints: tuple[JointNumbers, ...] = ()
    traceback: str | None = None
    cached: bool | None = None
    deviations: tuple[Deviation, ...] = ()
    reference_h: float | None = None
    e_successive: float | None = None

    @property
    def ok(self) -> bool:
        """Whether the run completed without an error (whatever its verdict)."""
        return self.status == "ok"

    @property
    def stable(self) -> bool:
        return self.verdict == "stable"

    def judged(self, verdict) -> None:
        """Write a :class:`cosim.studies.verdict.Verdict` into the row (label, criteria, divergence time)."""
        for name, value in verdict.columns().items():
            setattr(self, name, value)

    def errored(self, error: str, traceback: str | None = None) -> None:
        """Mark the row as an error row."""
        self.status, self.verdict, self.error = "error", "error", error
        if traceback is not None:
            self.traceback = traceback

    def to_dict(self, timing: bool = True) -> dict[str, object]:
        """The row in its column order, unset optional fields left out; ``timing=False``: without
        :data:`~cosim.studies.row.TIMING` (the table's form)."""
        d: dict[str, object] = {"key": self.key}
        for name in ("loop", "label", "controller", "variation", "scheme", "h", "t_stop", "phase", "status",
                     "verdict", *VERDICT_COLUMNS, "t_diverged", "divergence", "error", "n_steps", "wall_s"):
            d[name] = getattr(self, name)
        for name in ("ignored_parameters", "steps_done"):
            if getattr(self, name) is not None:
                d[name] = getattr(self, name)
        for j, m in enumerate(self.joints, start=1):
            d.update({f"{name}[{j}]": getattr(m, name) for name in JOINT_METRICS})
        for name in ("traceback", "cached"):
            if getattr(self, name) is not None:
                d[name] = getattr(self, name)
        for j, dev in enumerate(self.deviations, start=1):
            d.update({f"{name}[{j}]": getattr(dev, name) for name in DEVIATIONS})
        for name in ("reference_h", "e_successive"):
            if getattr(self, name) is not None:
                d[name] = getattr(self, name)
        if not timing:
            for name in TIMING:
                d.pop(name, None)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> StudyRow:
        """The row :meth:`to_dict` gave (``KeyError``/``TypeError`` for one that is not)."""
        scalar = {f.name for f in fields(cls)} - {"joints", "deviations"}
        row = cls(**{k: v for k, v in d.items() if k in scalar})
        return replace(row, joints=tuple(JointNumbers(**v) for v in _per_joint(d, JOINT_METRICS)),
                       deviations=tuple(Deviation(**v) for v in _per_joint(d, DEVIATIONS)))


def _per_joint(d: Mapping[str, object], names: Sequence[str]) -> list[dict[str, float]]:
    """``[{name: d["name[1]"], ...}, {name: d["name[2]"], ...}, ...]`` for the joints ``d`` has."""
    out = []
    while all(f"{name}[{len(out) + 1}]" in d for name in names):
        out.append({name: d[f"{name}[{len(out) + 1}]"] for name in names})
    return out
