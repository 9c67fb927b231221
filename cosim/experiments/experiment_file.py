"""An experiment file: what ``arnn-cosim run`` runs, as TOML; the one used is saved with the results.

Every key is optional; a key given on the command line wins over the file::

    # experiment.toml
    scenarios = ["fig4", "baselines"]    # names of cosim.experiments.scenarios.SCENARIOS
    h = 1e-5                             # communication step (s), > 0
    t_stop = 10.0                        # stop time (s), > 0, a whole number of steps
    scheme = "gauss-seidel"              # or "jacobi"
    out = "results"                      # results folder
    fmu_dir = "build/fmus"               # where the FMUs are built and cached

    [parameters]                         # the vocabulary of cosim.experiments.parameters
    "plant.m[3]" = 3.2
    "controller.L2" = 40                 # every joint
    "arnn.eta_P" = [0.5, 0.07, 0.05]     # each joint, in order

:func:`load` refuses an unknown key (with the closest known ones), a value of the wrong type, a
non-finite, zero or negative ``h`` or ``t_stop``, a number too large for a double, and a number
written in a form the command line does not take (``1_5``, ``0x1f``, ``inf``: TOML reads them,
``-p`` does not), naming the file, the key or the line.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path

from cosim.errors import ScenarioError
from cosim.experiments.number_syntax import is_decimal

SCHEMES = ("gauss-seidel", "jacobi")


class ExperimentFileError(ScenarioError):
    """An experiment file cannot be read or holds a bad key or value (the message names both)."""


@dataclass(frozen=True)
class Experiment:
    """The settings of one ``arnn-cosim run`` (``None``: the scenarios' own default).

    Parameters
    ----------
    scenarios
        Scenario names, or ``None`` for all of them.
    h, t_stop
        Communication step and stop time (s).
    scheme
        ``"gauss-seidel"`` or ``"jacobi"``.
    out, fmu_dir
        Results folder and FMU folder.
    parameters
        Parameter assignments as text (``"plant.m[3]=3.2"``), in order.
    """

    scenarios: tuple[str, ...] | None = None
    h: float | None = None
    t_stop: float | None = None
    scheme: str | None = None
    out: str | None = None
    fmu_dir: str | None = None
    parameters: tuple[str, ...] = field(default_factory=tuple)

    def overridden(self, **given) -> Experiment:
        """A copy with every key of ``given`` that is not ``None`` (the command line's) in place.

        Parameter assignments are merged: the file's first, then the command line's, which win
        where both set a value (an assignment of the same ``instance.name`` in the file is dropped;
        ``controller.L2[1]=50`` after the file's ``controller.L2 = 40`` changes joint 1 only).
        """
        changes = {k: v for k, v in given.items() if v is not None}
        if "parameters" in changes:
            mine = {_target(t) for t in changes["parameters"]}
            changes["parameters"] = (*(t for t in self.parameters if _target(t) not in mine),
                                     *changes["parameters"])
        return Experiment(**{**{f.name: getattr(self, f.name) for f in fields(self)}, **changes})

    def to_toml(self) -> str:
        """The experiment as a TOML file that :func:`load` reads back to the same :class:`Experiment`."""
        lines = ["# arnn-cosim run experiment; rerun with: arnn-cosim run --experiment <this file>"]
        for key in ("scenarios", "h", "t_stop", "scheme", "out", "fmu_dir"):
            value = getattr(self, key)
            if value is not None:
                lines.append(f"{key} = {_toml_value(value)}")
        if self.parameters:
            lines += ["", "[parameters]"]
            for text in self.parameters:
                left, _, right = text.partition("=")
                numbers = [float(v) for v in right.split(",")]
                rhs = _toml_value(numbers[0]) if len(numbers) == 1 else _toml_value(numbers)
                lines.append(f"{_toml_value(left.strip())} = {rhs}")
        return "\n".join(lines) + "\n"


def _target(text: str) -> str:
    """``"instance.name"`` of an assignment's text (``"controller.L2=40"`` -> ``"controller.L2"``)."""
    return text.partition("=")[0].strip()


def _toml_value(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)  # shortest round-trip text; finite by construction
    return str(v)


#: Where a TOML number starts: after ``=``, ``[``, ``,`` or ``{`` and optional blanks or line breaks.
_NUMBER_TOKEN = re.compile(r"(?<=[=\[,{])\s*([+-]?(?:[0-9]|inf|nan)[0-9A-Za-z_.:+-]*)")


def _shown(value: object) -> str:
    """``repr(value)``, shortened for a number of hundreds of digits."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"


def _as_float(value: object, what: str) -> float:
    """A TOML number as a finite float, or an :class:`ExperimentFileError` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ExperimentFileError(f"{what} = {_shown(value)} must be a number")
    try:
        x = float(value)
    except OverflowError:
        raise ExperimentFileError(f"{what} = {_shown(value)} is too large for a double (at most about "
                                  "1.8e308); write the value you mean") from None
    if not math.isfinite(x):
        raise ExperimentFileError(f"{what} = {_shown(value)} must be a finite number")
    return x


def positive_seconds(value: object, what: str) -> float:
    """``value`` as a finite float > 0, or an :class:`ExperimentFileError` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ExperimentFileError(f"{what} = {_shown(value)} must be a number of seconds > 0")
    x = _as_float(value, what)
    if not x > 0:
        raise ExperimentFileError(f"{what} = {_shown(value)} must be a finite number of seconds > 0")
    return x


def _strip_strings_and_comments(text: str) -> str:
    """``text`` with every TOML string's content and every comment blanked (same length), so the
    numbers can be found by position."""
    out, i, n = list(text), 0, len(text)
    while i < n:
        c = text[i]
        if c == "#":
            j = text.find("\n", i)
            j = n if j < 0 else j
            out[i:j] = " " * (j - i)
            i = j
        elif c in "\"'":
            delim = c * 3 if text.startswith(c * 3, i) else c
            j = i + len(delim)
            while j < n and not text.startswith(delim, j):
                j += 2 if (c == '"' and text[j] == "\\") else 1
            j = min(n, j + len(delim))
            out[i:j] = "s" * (j - i)  # a string stays a token, so nothing after it looks like a value start
            i = j
        else:
            i += 1
    return "".join(out)


def _check_number_syntax(text: str, where: str) -> None:
    """Refuse a number written otherwise than as the command line reads numbers.

    TOML also reads ``1_5`` (15), ``0x1f``, ``0o17``, ``0b101``, ``inf`` and ``nan``; an
    experiment file takes the numbers ``-p`` takes, decimal digits with an optional fraction and
    exponent, so that a typo such as ``1_5`` for ``1.5`` is an error and not 15.
    """
    bare = _strip_strings_and_comments(text)
    for m in _NUMBER_TOKEN.finditer(bare):
        token = m.group(1).rstrip(",]} \t")
        if token and not is_decimal(token):
            line = text.count("\n", 0, m.start(1)) + 1
            raise ExperimentFileError(f"{where}, line {line}: {token!r} is not a number as arnn-cosim reads "
                                      "them: write decimal digits with an optional fraction and exponent, such as "
                                      "15, 1.5 or 2e-3 (no '_', 0x, 0o, 0b, inf or nan)")


def _text(value: object, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ExperimentFileError(f"{what} = {value!r} must be a non-empty string")
    return value


def from_mapping(data: Mapping[str, object], where: str) -> Experiment:
    """An :class:`Experiment` from parsed TOML ``data``; ``where`` names the file in messages."""
    known = [f.name for f in fields(Experiment)]
    for key in data:
        if key not in known:
            close = difflib.get_close_matches(key, known, n=2)
            hint = f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""
            raise ExperimentFileError(f"{where}: unknown key {key!r}{hint}; keys: {', '.join(known)}")
    kw: dict[str, object] = {}
    if "scenarios" in data:
        sc = data["scenarios"]
        if isinstance(sc, str):
            sc = [sc]
        if not isinstance(sc, list) or not sc:
            raise ExperimentFileError(f"{where}: scenarios = {data['scenarios']!r} must be a list of names")
        kw["scenarios"] = tuple(_text(s, f"{where}: scenarios entry") for s in sc)
    for key in ("h", "t_stop"):
        if key in data:
            kw[key] = positive_seconds(data[key], f"{where}: {key}")
    if "scheme" in data:
        scheme = _text(data["scheme"], f"{where}: scheme")
        if scheme not in SCHEMES:
            raise ExperimentFileError(f"{where}: scheme = {scheme!r} must be one of {', '.join(SCHEMES)}")
        kw["scheme"] = scheme
    for key in ("out", "fmu_dir"):
        if key in data:
            kw[key] = _text(data[key], f"{where}: {key}")
    if "parameters" in data:
        table = data["parameters"]
        if not isinstance(table, Mapping):
            raise ExperimentFileError(f"{where}: [parameters] must be a table of \"instance.name\" = value")
        texts = []
        for name, value in table.items():
            vals = value if isinstance(value, list) else [value]
            if not vals or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in vals):
                raise ExperimentFileError(f"{where}: parameters.{name} = {_shown(value)} must be a number or a "
                                          "list of numbers")
            texts.append(f"{name}=" + ",".join(repr(_as_float(v, f"{where}: parameters.{name}")) for v in vals))
        kw["parameters"] = tuple(texts)
    return Experiment(**kw)  # type: ignore[arg-type]


def load(path: str | Path) -> Experiment:
    """Read an experiment file.

    Raises
    ------
    ExperimentFileError
        The file is missing, unreadable, not TOML, or holds an unknown key or a bad value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ExperimentFileError(f"experiment file {path} does not exist") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ExperimentFileError(f"experiment file {path} cannot be read ({e})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ExperimentFileError(f"experiment file {path} is not valid TOML: {e}") from None
    _check_number_syntax(text, str(path))
    return from_mapping(data, str(path))
