"""How arnn-cosim reads a number: one decimal syntax for parameter assignments (``-p``) and
experiment files.

A number is decimal digits with an optional fraction and exponent (``15``, ``1.5``, ``-2e-3``,
``.5``, ``2.5E+2``).  Python's ``float`` and TOML read more: ``1_5`` (as 15), ``0x10``, ``0o17``,
``0b101``, ``inf`` and ``nan``; none of these is a parameter value, so that a typo such as ``1_5``
for ``1.5`` is an error and not 15.  This module imports nothing heavy, so that reading an
experiment file does not load the models.
"""

from __future__ import annotations

import math
import re

from cosim.errors import ParameterError

#: A decimal number: sign, digits with an optional fraction, an optional exponent.
_NUMBER = re.compile(r"[+-]?(?P<mantissa>[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE](?P<exponent>[+-]?[0-9]+))?")
#: Significant digits a number may have: a double holds 17, so more can only be a typo.
MAX_DIGITS = 25
NUMBERS = "decimal numbers such as 3.2, -40, 1e-3 or 2.5E+2 (no underscores, hex, inf or nan)"


def is_decimal(text: str) -> bool:
    """Whether ``text`` (exactly, no blanks) is a number in the decimal syntax."""
    return _NUMBER.fullmatch(text) is not None


def parse_number(text: str, what: str) -> float:
    """The finite float ``text`` writes in decimal, or a :class:`~fmu_src.errors.ParameterError`
    naming ``what`` and saying what is accepted.

    Python's ``float`` also reads ``1_5`` (as 15), ``inf`` and ``nan``, and ``int`` reads
    ``0x10``; a parameter value is none of these.  At most :data:`MAX_DIGITS` significant digits
    and a finite result (``1e400`` is refused).
    """
    t = text.strip()
    m = _NUMBER.fullmatch(t)
    if m is None:
        finite = "finite " if t.lower().lstrip("+-") in ("inf", "infinity", "nan") else ""
        raise ParameterError(f"{what}: {t!r} is not a {finite}number; write {NUMBERS}")
    digits = m.group("mantissa").replace(".", "").lstrip("0")
    if len(digits) > MAX_DIGITS:
        raise ParameterError(f"{what}: {t[:20]}... has {len(digits)} significant digits; a value has at most "
                             f"{MAX_DIGITS} (a double holds 17)")
    x = float(t)
    if not math.isfinite(x):
        raise ParameterError(f"{what}: {t!r} is beyond the range of a double (about 1.8e308)")
    return x
