"""The one result type of a co-simulation run, and how it is saved.

A :class:`SimulationResult` is time plus named signals with units, always
the same shape, whether the run finished, diverged or was interrupted.
Signals are keyed by the *qualified* name ``"<instance>.<variable>"``
(for example ``"plant.q[1]"``, ``"controller.tau[2]"``), because two FMUs
may have variables of the same name (the plant's output ``q[1]`` feeds the
controller's input ``q[1]``).

Saving (:meth:`SimulationResult.save`) writes, each file atomically:

``<stem>.npz``
    ``time`` (n,), ``data`` (n, m), ``names`` (m,), ``units`` (m,).
``<stem>.json``
    The metadata: each FMU's GUID and sha256, parameter values, ``h``,
    ``scheme``, package versions, wall time, divergence information.
``<stem>.<instance>.csv``
    One FMPy-compatible CSV per FMU instance (the layout :func:`fmpy.util.write_csv`
    writes and :func:`fmpy.util.read_csv` reads, values with 17 significant digits so
    doubles round-trip exactly): first column ``"time"``,
    then one column per recorded variable headed by its FMU variable name,
    for example ``"q[1]"``; so a column can be compared directly with
    ``fmpy.simulate_fmu`` output of that FMU.
``<stem>.manifest.json``
    Written last (the old one removed first): every file's size, SHA-256 and row count
    (:mod:`cosim.results.manifest`).  :meth:`SimulationResult.load` verifies it, so a set that
    a save left half-written, that mixes two saves, or whose files were altered is refused.

A result never holds a non-finite value: the master stops *before*
recording a row that contains one (see :mod:`cosim.master.cosimulation`).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.results import manifest
from cosim.results.atomic import atomic_open, atomic_write_bytes, atomic_write_text
from cosim.errors import ResultFileError


def qualified(instance: str, variable: str) -> str:
    """The result key of ``variable`` of FMU ``instance``: ``"instance.variable"``."""
    return f"{instance}.{variable}"


def split_qualified(name: str) -> tuple[str, str]:
    """Inverse of :func:`qualified`: ``"plant.q[1]"`` -> ``("plant", "q[1]")``."""
    instance, sep, variable = name.partition(".")
    if not sep or not instance or not variable:
        raise KeyError(f"{name!r} is not a qualified signal name like 'plant.q[1]'")
    return instance, variable


@dataclass(frozen=True)
class Divergence:
    """Why and where a run stopped early.

    Parameters
    ----------
    time
        Communication point ``t = t0 + k h`` at which the problem was seen (s).
    step
        The step count ``k``.
    instance
        The FMU instance name (``"plant"``, ``"controller"``).
    variable
        The offending variable, or ``""`` when an FMI call failed.
    value
        The offending value (``nan``/``inf`` or beyond the bound), or ``None``.
    reason
        ``"non-finite"``, ``"bound"`` or ``"fmi-status"``.
    message
        What the FMU logged around the failure (may be empty).
    call
        For ``"fmi-status"``: the failed call and its status, e.g.
        ``"fmi2DoStep returned Discard"``.
    """

    time: float
    step: int
    instance: str
    variable: str
    value: float | None
    reason: str
    message: str = ""
    call: str = ""

    def describe(self) -> str:
        """One line for a user: when, which FMU, which variable, why, and the FMU's log."""
        where = f"{self.instance}.{self.variable}" if self.variable else self.instance
        if self.reason == "non-finite":
            what = f"{where} became {self.value!r}"
        elif self.reason == "bound":
            what = f"|{where}| = {abs(self.value):.6g} exceeded the divergence bound"
        else:
            what = f"{self.instance}: {self.call or 'an FMI call returned an error status'}"
        text = f"diverged at t = {self.time:.9g} s (step {self.step}): {what}"
        if self.message:
            text += f"; FMU log: {self.message.strip()}"
        return text

    def to_json(self) -> dict[str, Any]:
        """A JSON-safe dict (non-finite values as strings)."""
        v = self.value
        return {
            "time": self.time,
            "step": self.step,
            "instance": self.instance,
            "variable": self.variable,
            "value": None if v is None else (v if math.isfinite(v) else repr(v)),
            "reason": self.reason,
            "message": self.message,
            "call": self.call,
            "description": self.describe(),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Divergence:
        """Inverse of :meth:`to_json`."""
        v = d["value"]
        return cls(
            time=float(d["time"]),
            step=int(d["step"]),
            instance=d["instance"],
            variable=d["variable"],
            value=None if v is None else float(v),
            reason=d["reason"],
            message=d.get("message", ""),
            call=d.get("call", ""),
        )


@dataclass
class SimulationResult:
    """Time plus named signals with units.

    Parameters
    ----------
    time
        Communication points of the recorded rows, shape ``(n,)`` (s).
    signals
        Qualified name -> values, each shape ``(n,)``.
    units
        Qualified name -> unit string (``""`` when dimensionless).
    divergence
        Set when the run stopped early because of divergence or an FMU error.
    interrupted
        ``True`` when the run was stopped by Ctrl-C (``KeyboardInterrupt``).
    metadata
        Everything needed to reproduce the run (see :mod:`cosim.master.cosimulation`).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    divergence: Divergence | None = None
    interrupted: bool = False
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        n = self.time.shape[0]
        for name, values in list(self.signals.items()):
            values = np.asarray(values, dtype=float)
            if values.shape != (n,):
                raise ValueError(f"signal {name!r} has shape {values.shape}, time has ({n},)")
            self.signals[name] = values
            split_qualified(name)
        for name in self.signals:
            self.units.setdefault(name, "")

    # -- access ---------------------------------------------------------

    @property
    def diverged(self) -> bool:
        """Whether the run stopped early because of divergence or an FMU error."""
        return self.divergence is not None

    @property
    def complete(self) -> bool:
        """Whether the run reached ``t_stop`` (neither diverged nor interrupted)."""
        return not self.diverged and not self.interrupted

    @property
    def names(self) -> list[str]:
        """Qualified signal names, in recording order."""
        return list(self.signals)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(
                f"no signal {name!r} in this result; recorded: {', '.join(self.signals) or 'none'}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self.signals

    def __len__(self) -> int:
        return self.time.shape[0]

    def instances(self) -> list[str]:
        """FMU instance names that have recorded signals, in recording order."""
        seen: dict[str, None] = {}
        for name in self.signals:
            seen.setdefault(split_qualified(name)[0], None)
        return list(seen)

    def to_structured(self, instance: str) -> np.ndarray:
        """One instance's signals as an FMPy-style structured array (``time`` + FMU variable names)."""
        names = [split_qualified(k)[1] for k in self.signals if split_qualified(k)[0] == instance]
        if not names:
            raise KeyError(f"no signals recorded for instance {instance!r}; instances: {self.instances()}")
        dtype = np.dtype([("time", float)] + [(v, float) for v in names])
        out = np.empty(len(self), dtype=dtype)
        out["time"] = self.time
        for v in names:
            out[v] = self.signals[qualified(instance, v)]
        return out

    # -- saving ---------------------------------------------------------

    def _check_finite(self) -> None:
        for name, values in self.signals.items():
            if not np.all(np.isfinite(values)):
                raise ValueError(
                    f"signal {name!r} holds a non-finite value; the master must stop before "
                    "recording one (this is a bug in the code that built this result)"
                )

    def metadata_json(self) -> dict[str, Any]:
        """The metadata file's content: run metadata plus status and signal table."""
        return {
            **self.metadata,
            "status": "diverged" if self.diverged else ("interrupted" if self.interrupted else "complete"),
            "diverged": self.diverged,
            "interrupted": self.interrupted,
            "divergence": None if self.divergence is None else self.divergence.to_json(),
            "n_rows": len(self),
            "t_first": float(self.time[0]) if len(self) else None,
            "t_last": float(self.time[-1]) if len(self) else None,
            "signals": [{"name": k, "unit": self.units.get(k, "")} for k in self.signals],
        }

    def save(self, folder: str | Path, stem: str) -> dict[str, Path]:
        """Write ``<stem>.npz``, ``<stem>.json`` and one ``<stem>.<instance>.csv`` per instance.

        Each file is written atomically (temporary file, then :func:`os.replace`).
        Returns the written paths by kind (``"npz"``, ``"json"``, ``"csv:<instance>"``).
        """
        self._check_finite()
        folder = Path(folder)
        names = self.names
        data = np.column_stack([self.signals[k] for k in names]) if names else np.empty((len(self), 0))
        buf = io.BytesIO()
        np.savez_compressed(
            buf,
            time=self.time,
            data=data,
            names=np.array(names, dtype=str),
            units=np.array([self.units.get(k, "") for k in names], dtype=str),
        )
        manifest_path = folder / f"{stem}.manifest.json"
        manifest.begin(manifest_path)
        paths: dict[str, Path] = {}
        for instance in self.instances():
            path = folder / f"{stem}.{instance}.csv"
            _write_csv(path, self.to_structured(instance))
            paths[f"csv:{instance}"] = path
        paths["npz"] = atomic_write_bytes(folder / f"{stem}.npz", buf.getvalue())
        paths["json"] = atomic_write_text(
            folder / f"{stem}.json",
            json.dumps(self.metadata_json(), indent=2, default=_json_default, allow_nan=False) + "\n"
        )
        rows = {k: len(self) for k in paths if k != "json"}
        # The manifest last: its presence, verified, says the other files are complete and one set.
        paths["manifest"] = manifest.commit(manifest_path, dict(paths), rows, {"stem": stem})
        return paths

    @classmethod
    def load(cls, folder: str | Path, stem: str) -> SimulationResult:
        """Read back a result written by :meth:`save`, after verifying its manifest.

        Raises
        ------
        ResultFileError
            A file is missing, the set is incomplete, mixed or altered (manifest check), or the
            data are inconsistent.
        """
        folder = Path(folder)
        npz_path, json_path = folder / f"{stem}.npz", folder / f"{stem}.json"
        for p in (npz_path, json_path):
            if not p.is_file():
                raise ResultFileError(f"result file {p} is missing; was the run saved with stem {stem!r}?")
        doc = manifest.verify(folder / f"{stem}.manifest.json")
        listed = {e["path"] for e in doc["files"].values()}
        if not {npz_path.name, json_path.name} <= listed:
            raise ResultFileError(f"{folder / (stem + '.manifest.json')} does not list {stem}.npz and "
                                  f"{stem}.json: the result set is mixed; run it again")
        meta = json.loads(json_path.read_text(encoding="utf-8"))
        with np.load(npz_path) as z:
            time, data = z["time"], z["data"]
            names, units = [str(s) for s in z["names"]], [str(s) for s in z["units"]]
        if data.shape != (time.shape[0], len(names)):
            raise ResultFileError(f"{npz_path}: data shape {data.shape} does not match time and names")
        if time.shape[0] != doc["files"]["npz"].get("rows", time.shape[0]):
            raise ResultFileError(f"{npz_path}: {time.shape[0]} rows, the manifest says "
                                  f"{doc['files']['npz']['rows']}; run it again")
        divergence = meta.get("divergence")
        interrupted = bool(meta.get("interrupted", False))
        for key in ("status", "diverged", "interrupted", "divergence", "n_rows", "t_first", "t_last", "signals"):
            meta.pop(key, None)
        return cls(
            time=time,
            signals={k: data[:, i] for i, k in enumerate(names)},
            units=dict(zip(names, units)),
            divergence=None if divergence is None else Divergence.from_json(divergence),
            interrupted=interrupted,
            metadata=meta,
        )


def _write_csv(path: Path, table: np.ndarray) -> None:
    """FMPy's CSV layout (quoted header) with ``%.17g`` values, which round-trip doubles exactly, written atomically."""
    with atomic_open(path, "w") as f:
        f.write(",".join(f'"{n}"' for n in table.dtype.names) + "\n")
        cols = np.column_stack([table[n] for n in table.dtype.names])
        np.savetxt(f, cols, fmt="%.17g", delimiter=",")


def _json_default(obj: Any) -> Any:
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (set, frozenset, tuple)):
        return list(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")

