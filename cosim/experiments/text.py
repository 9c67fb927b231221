"""Text for a terminal: its width, and prose wrapped to it.

The commands print tables and messages to fit the terminal they print to: :func:`terminal_width`
is the ``COLUMNS`` environment variable when it is set, else the terminal's own width, and
``None`` (no limit) when the output is not a terminal, so that a file or a pipe gets whole lines.
:func:`wrap` breaks a line longer than the width at spaces, continuing it indented.  The tables
choose their own layout for a width (:func:`cosim.experiments.metrics.format_table`,
:func:`cosim.experiments.claims.format_claims`, :meth:`cosim.studies.sweep.SweepResult.summary`).
"""

from __future__ import annotations

import os
import shutil
import sys
import textwrap

#: The narrowest width a table is laid out for: below it, lines are as short as they can be.
MIN_WIDTH = 40


def terminal_width() -> int | None:
    """``COLUMNS`` if set to a whole number, else the width of the terminal stdout is, else ``None``."""
    columns = os.environ.get("COLUMNS", "").strip()
    if columns.isdigit() and int(columns) > 0:
        return max(MIN_WIDTH, int(columns))
    try:
        if sys.stdout.isatty():
            return max(MIN_WIDTH, shutil.get_terminal_size().columns)
    except (AttributeError, ValueError, OSError):
        pass
    return None


def wrap(text: str, width: int | None, indent: str = "    ") -> str:
    """Each line of ``text`` longer than ``width`` broken at spaces, the continuation lines indented
    by the line's own indentation plus ``indent``; ``width=None``: ``text`` as it is."""
    if width is None:
        return text
    out = []
    for line in text.split("\n"):
        if len(line) <= width:
            out.append(line)
            continue
        lead = line[: len(line) - len(line.lstrip())]
        out += textwrap.wrap(line.strip(), width, initial_indent=lead, subsequent_indent=lead + indent,
                             break_long_words=True, break_on_hyphens=False)
    return "\n".join(out)


def widest(text: str) -> int:
    """The length of the longest line of ``text``."""
    return max((len(line) for line in text.split("\n")), default=0)
