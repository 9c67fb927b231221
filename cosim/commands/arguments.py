"""Argument types the subcommands share: a number of seconds, a whole count.

Each is an ``argparse`` ``type=``: it returns the value or raises ``ArgumentTypeError`` with a
message that says what was given and what is accepted, which argparse prints beside the option.
"""

from __future__ import annotations

import argparse
import math


def positive_seconds(text: str) -> float:
    """argparse type: a finite number of seconds > 0 (0, negative, NaN and inf are refused)."""
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(x) and x > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number of seconds > 0")
    return x


def whole_number(text: str) -> int:
    """argparse type: a whole number >= 1 (workers, a density)."""
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if k < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return k


def add_force_option(parser: argparse.ArgumentParser) -> None:
    """``--force``: write into ``--out`` although it holds files arnn-cosim did not write.

    What that keeps is :class:`cosim.results.output.OutputFolder`'s rule: the foreign files stay,
    only a file at a path the command writes is replaced.
    """
    parser.add_argument("--force", action="store_true",
                        help="write into --out although it holds files arnn-cosim did not write (they are "
                             "kept; only a file at a path this command writes is replaced)")


def add_progress_options(parser: argparse.ArgumentParser, bars: str = "a progress bar") -> None:
    """``--progress`` / ``--no-progress`` (exclusive): ``bars`` shown even off a terminal, or none.

    ``bars`` names what is shown, ``"a progress bar"`` or ``"progress bars"``; the default
    (neither option, ``args.progress is None``) is bars on a terminal only.
    """
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--progress", action="store_true", default=None,
                       help=f"{bars} even when stderr is not a terminal")
    none = "no " + bars.removeprefix("a ")
    group.add_argument("--no-progress", action="store_true", help=none)
