"""What a step-size study runs: closed loops, variations, step grids, and one run's inputs as data.

Nothing here runs a simulation (that is :mod:`cosim.studies.runner`); this module
only says *what* to run, so that a study can be planned, hashed, cached and
sent to other processes as plain picklable data.

The pieces
----------
:class:`~cosim.experiments.closed_loop.ClosedLoop`
    One closed loop, the same object a scenario runs: a plant FMU and a controller FMU (by
    model identifier, looked up in a ``{identifier: path}`` mapping), the number of joints
    ``n``, its parameter values and events.
:class:`Variation`
    A named set of extra parameter overrides crossed with every loop
    (payload on the last link, disturbance on or off, RBF width, gains).
:class:`Case`
    One run: loop, variation, ``scheme``, ``h``, ``t_stop`` and the
    recording settings.  :meth:`Case.key` is the sha256 of everything that
    determines its result (including the sha256 of both FMU files), which
    names its cache entry, so an interrupted study restarted with the same
    inputs skips the runs it already has.

Step grids
----------
The grid steps are ``h = h_ref 2^-k`` (:func:`halving_grid`): successive
halvings give the observed order ``p = log2(e_h / e_{h/2})`` directly, and
with ``h_ref = 4 ms`` every grid step divides every ``t_stop`` that is a
multiple of 4 ms and the comparison grid, so runs at different ``h`` are
compared at the same instants without interpolation.  Bisection steps are
arbitrary; their ``t_stop`` is rounded up to a whole number of steps
(:func:`steps_for`).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

from cosim.experiments.closed_loop import ClosedLoop, disturbance_parameters
from cosim.master.options import SCHEMES
from cosim.studies.errors import SweepError
from cosim.studies.verdict import Thresholds

__all__ = ["NOMINAL", "ROW_SCHEMA", "Case", "Recording", "SweepError", "Variation", "crossed_variations",
           "halving_grid", "log_grid", "plan_grid", "steps_for", "with_step"]

#: Bump when the meaning of a cached row changes, so old cache entries are not reused.
ROW_SCHEMA = 4


def _frozen(d) -> tuple[tuple[str, float], ...]:
    """Parameter overrides as sorted ``(name, value)`` pairs: hashable and picklable (a dict is accepted)."""
    items = d.items() if isinstance(d, Mapping) else (d or ())
    return tuple(sorted((str(k), float(v)) for k, v in items))


@dataclass(frozen=True)
class Variation:
    """Extra parameter overrides crossed with every loop (applied after the loop's own).

    A value applies to the loops whose FMU has that parameter (an RBF width
    changes the ARNN and the RBFNN, not the PD law); the row of a run lists
    the names it left out in ``ignored_parameters``.

    ``payload`` (kg) is added to the mass ``m[n]`` of the last link: the
    plant FMU's value ``m[n]`` is read from the model description at run
    time and ``payload`` added to it (or to ``plant_parameters["m[n]"]`` if
    given).
    """

    label: str = "nominal"
    plant_parameters: tuple[tuple[str, float], ...] = ()
    controller_parameters: tuple[tuple[str, float], ...] = ()
    payload: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "plant_parameters", _frozen(self.plant_parameters))
        object.__setattr__(self, "controller_parameters", _frozen(self.controller_parameters))
        if not (math.isfinite(self.payload) and self.payload >= 0):
            raise SweepError(f"variation {self.label!r}: payload must be a finite mass >= 0 kg, not {self.payload!r}")


NOMINAL = Variation()


@dataclass(frozen=True)
class Recording:
    """How a run is recorded and judged (shared by every case of a study).

    Parameters
    ----------
    sample
        Spacing (s) of the recorded rows for ``h <= sample`` (every step
        when ``h > sample``).  Deviations between runs are taken at the
        instants both recorded.  Default 4 ms, the largest grid step, so
        every grid run records the same instants (and a recorded row costs
        the master about 0.2 ms, far more than a step).
    bound
        Divergence bound on every connected and recorded value (the
        master's ``bound``): a run stops at the first communication point
        where a value exceeds it.  Default 1e6, the scenarios' bound (the
        ARNN legitimately commands 5e4 N m in its first millisecond).
    thresholds
        The numbers of the verdict's criteria (:class:`cosim.studies.verdict.Thresholds`).
    """

    sample: float = 4e-3
    bound: float = 1e6
    thresholds: Thresholds = Thresholds()

    def __post_init__(self) -> None:
        for name in ("sample", "bound"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise SweepError(f"recording setting {name} = {v!r} must be a finite number > 0")
        if not isinstance(self.thresholds, Thresholds):
            raise SweepError(f"recording thresholds must be a cosim.studies.verdict.Thresholds, not {self.thresholds!r}")

    def record_every(self, h: float) -> int:
        """Recording stride of a run with step ``h``."""
        return max(1, int(round(self.sample / h))) if h <= self.sample * (1 + 1e-9) else 1


@dataclass(frozen=True)
class Case:
    """One run of a study (all it needs, as data).

    ``phase`` is ``"grid"`` (a step of the planned grid) or ``"bisection"``
    (a step chosen by the boundary search); it is part of the row, not of
    the key, so the same ``h`` is never run twice.
    """

    loop: ClosedLoop
    variation: Variation
    scheme: str
    h: float
    t_stop: float
    recording: Recording = Recording()
    phase: str = "grid"

    @property
    def group(self) -> tuple[str, str, str]:
        """``(loop key, variation label, scheme)``: the cases that share one stability boundary."""
        return (self.loop.key, self.variation.label, self.scheme)

    def parameters(self) -> dict[str, dict[str, float]]:
        """``{"plant": ..., "controller": ...}`` overrides (payload applied later, by the worker)."""
        own = self.loop.parameters()
        return {
            "plant": {**own["plant"], **dict(self.variation.plant_parameters)},
            "controller": {**own["controller"], **dict(self.variation.controller_parameters)},
        }

    def inputs(self, fmu_sha256: Mapping[str, str]) -> dict:
        """Everything that determines this run's result, as JSON-ready data (a loop's events only
        when it has some, so the keys of loops without events stay what they were)."""
        events = [[repr(float(e.time)), e.instance, e.name, repr(float(e.value))]
                  for e in self.loop.events_until(self.t_stop)]
        return {**({"events": events} if events else {}),
            "schema": ROW_SCHEMA,
            "plant": [self.loop.plant, fmu_sha256[self.loop.plant]],
            "controller": [self.loop.controller, fmu_sha256[self.loop.controller]],
            "n_joints": self.loop.n_joints,
            "parameters": self.parameters(),
            "payload": self.variation.payload,
            "scheme": self.scheme,
            "h": repr(float(self.h)),
            "t_stop": repr(float(self.t_stop)),
            "recording": [repr(self.recording.sample), repr(self.recording.bound)],
            "thresholds": {k: repr(float(v)) for k, v in self.recording.thresholds.to_json().items()},
        }

    def key(self, fmu_sha256: Mapping[str, str]) -> str:
        """sha256 (hex, first 20 digits) of :meth:`inputs`: the name of this run's cache entry."""
        text = json.dumps(self.inputs(fmu_sha256), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:20]


def halving_grid(h_max: float, h_min: float, h_ref: float = 4e-3) -> list[float]:
    """Steps ``h_ref 2^-k`` with ``h_min <= h <= h_max``, largest first.

    Raises :class:`SweepError` if the range holds no such step.
    """
    if not (0 < h_min <= h_max):
        raise SweepError(f"step range needs 0 < h_min <= h_max, got h_min = {h_min!r}, h_max = {h_max!r}")
    k_lo = math.ceil(math.log2(h_ref / h_max) - 1e-9)
    k_hi = math.floor(math.log2(h_ref / h_min) + 1e-9)
    hs = [h_ref * 2.0 ** -k for k in range(k_lo, k_hi + 1)]
    if not hs:
        raise SweepError(f"no step h_ref 2^-k (h_ref = {h_ref:g} s) lies in [{h_min:g}, {h_max:g}] s")
    return hs


def log_grid(h_max: float, h_min: float, count: int) -> list[float]:
    """``count`` log-spaced steps from ``h_max`` down to ``h_min`` (largest first)."""
    if count < 2:
        raise SweepError(f"a log-spaced range needs at least 2 steps, not {count}")
    if not (0 < h_min < h_max):
        raise SweepError(f"step range needs 0 < h_min < h_max, got {h_min!r}, {h_max!r}")
    r = (h_min / h_max) ** (1.0 / (count - 1))
    return [h_max * r**k for k in range(count)]


def steps_for(h: float, t_stop: float) -> float:
    """The stop time of a run with step ``h``: ``t_stop`` if ``h`` divides it, else rounded up to ``N h``."""
    n = t_stop / h
    if abs(n - round(n)) <= 1e-9 * max(1.0, n):
        return t_stop
    return math.ceil(n) * h


def plan_grid(
    loops: Sequence[ClosedLoop],
    steps: Mapping[str, Sequence[float]] | Sequence[float],
    t_stop: float,
    schemes: Sequence[str] = ("gauss-seidel", "jacobi"),
    variations: Sequence[Variation] = (NOMINAL,),
    recording: Recording = Recording(),
) -> list[Case]:
    """Every (loop, variation, scheme, h) case of the grid, in a fixed order.

    ``steps`` is one list for every loop or ``{loop key: list}``.
    """
    if not loops:
        raise SweepError("a study needs at least one loop (controller)")
    for s in schemes:
        if s not in SCHEMES:
            raise SweepError(f"scheme must be one of {SCHEMES}, not {s!r}")
    labels = [v.label for v in variations]
    if len(set(labels)) != len(labels):
        raise SweepError(f"variation labels must be unique: {labels}")
    keys = [lp.key for lp in loops]
    if len(set(keys)) != len(keys):
        raise SweepError(f"loop keys must be unique: {keys}")
    cases = []
    for lp in loops:
        hs = steps.get(lp.key) if isinstance(steps, Mapping) else steps
        if not hs:
            raise SweepError(f"no steps given for loop {lp.key!r}")
        for var in variations:
            for scheme in schemes:
                for h in sorted(set(float(x) for x in hs), reverse=True):
                    if not (h > 0 and math.isfinite(h)):
                        raise SweepError(f"step h must be a positive finite number, not {h!r}")
                    cases.append(Case(lp, var, scheme, h, steps_for(h, t_stop), recording))
    return cases


def crossed_variations(
    payloads: Iterable[float] = (0.0,),
    disturbances: Iterable[bool | None] = (None,),
    axes: Mapping[str, Sequence[tuple[str, Mapping[str, Mapping[str, float]]]]] | None = None,
    n_joints: int = 3,
) -> list[Variation]:
    """The cross product of payloads, disturbance on/off (``None``: the loop's own) and parameter axes.

    Parameters
    ----------
    payloads
        Masses (kg) added to the last link.
    disturbances
        ``True``/``False`` switch the plant's ``tau_d`` on/off; ``None`` keeps the loop's.
    axes
        Axis label (``"controller.L2"``) -> its values, each ``(value label, {"plant": {...},
        "controller": {...}})`` with FMU parameter names, as
        :func:`cosim.experiments.parameters.resolve` gives them: the command line's ``--vary``.
    n_joints
        Joints of the plant (for the disturbance parameters).
    """
    items = sorted((axes or {}).items())
    out = []
    for payload in payloads:
        for dist in disturbances:
            for combo in itertools.product(*[values for _, values in items]):
                parts, plant_p, ctrl_p = [], {}, {}
                if payload:
                    parts.append(f"payload={payload:g}kg")
                if dist is not None:
                    parts.append("dist" if dist else "nodist")
                    plant_p.update(disturbance_parameters(bool(dist), n=n_joints))
                for (axis, _), (value_label, values) in zip(items, combo):
                    parts.append(f"{axis}={value_label}")
                    plant_p.update(values.get("plant", {}))
                    ctrl_p.update(values.get("controller", {}))
                out.append(Variation(",".join(parts) or "nominal", plant_p, ctrl_p, float(payload)))
    return out


def with_step(case: Case, h: float, t_stop: float, phase: str) -> Case:
    """``case`` at step ``h`` (stop time ``t_stop`` rounded up to whole steps), tagged with ``phase``."""
    return replace(case, h=float(h), t_stop=steps_for(h, t_stop), phase=phase)
