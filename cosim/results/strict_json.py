"""JSON that every parser reads: no NaN or Infinity (``null`` instead), numpy scalars as numbers.

Python's ``json`` module writes ``NaN`` and ``Infinity`` by default, which are not JSON; every JSON
file the project writes goes through :func:`dumps`, which turns a non-finite float into ``null``
(an undefined metric, an unbounded bracket) and refuses anything else it cannot represent.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping

import numpy as np


def clean(obj):
    """A copy of ``obj`` with non-finite floats as ``None`` and numpy values as Python ones."""
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, (np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    if isinstance(obj, Mapping):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    return obj


def dumps(obj, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (see :func:`clean`), ending in a newline."""
    return json.dumps(clean(obj), indent=indent, allow_nan=False) + "\n"


def csv_cell(v) -> str:
    """A CSV cell: empty for ``None`` and non-finite numbers, ``repr`` for floats (round-trips)."""
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        x = float(v)
        return repr(x) if math.isfinite(x) else ""
    if isinstance(v, (np.integer, np.bool_)):
        return str(v.item())
    return v
