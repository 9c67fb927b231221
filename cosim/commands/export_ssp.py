"""``arnn-cosim export-ssp``: the plant and a controller, coupled, as one SSP 1.0 file.

Example::

    arnn-cosim export-ssp --out build/ARNNManipulator.ssp --h 1e-5 --t-stop 10 \\
        --param plant.d_amp[1]=0 --param controller.L2[1]=40

The FMUs are taken from ``--fmu-dir`` (default ``build/fmus``, where ``arnn-cosim build`` puts
them) and built there first if missing or out of date (``fmu_src.build_fmu`` reuses an FMU whose
GUID, a hash of everything that determines it, is current).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

from cosim.registry import CONTROLLERS, PLANT


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments (no heavy imports here)."""
    parser.add_argument("--out", type=Path, default=Path("build") / "ARNNManipulator.ssp",
                        help="the .ssp file to write (default: %(default)s)")
    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default="ARNNController",
                        help="the controller FMU coupled with the plant (default: %(default)s)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are, or are built if missing (default: %(default)s)")
    parser.add_argument("--h", type=float, default=1e-5,
                        help="communication step in s, written as the OSP fixed-step annotation "
                             "(default: %(default)g; the paper's gains need about 1e-5 s in "
                             "Jacobi order)")
    parser.add_argument("--t-stop", type=float, default=10.0,
                        help="DefaultExperiment stopTime in s (default: %(default)g)")
    parser.add_argument("--param", action="append", default=None, metavar="INSTANCE.NAME=VALUE",
                        help="a parameter value bound in the SSD, e.g. plant.d_amp[1]=0 "
                             "(repeatable; instances: plant, controller)")


def parse_assignments(items: Sequence[str]) -> dict[str, dict[str, float]]:
    """``["plant.d_amp[1]=0", ...]`` -> ``{"plant": {"d_amp[1]": 0.0}}``.

    Raises
    ------
    ParameterError
        An item is not ``instance.parameter=value`` with a finite number.
    """
    from cosim.errors import ParameterError

    out: dict[str, dict[str, float]] = {}
    for item in items:
        left, eq, value = item.partition("=")
        inst, dot, pname = left.strip().partition(".")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not (eq and dot and inst and pname) or not math.isfinite(number):
            raise ParameterError(
                f"parameter assignment {item!r} must read 'instance.parameter=value' with a finite "
                "number, e.g. 'plant.d_amp[1]=0'"
            )
        out.setdefault(inst, {})[pname.strip()] = number
    return out


def main(args: argparse.Namespace) -> int:
    """Write the SSP; print its path.  Exit status 2 with a message on a bad argument."""
    from cosim.errors import ArnnCosimError
    from cosim.experiments.experiment import build_fmus
    from cosim.experiments.scenarios import loop_connections
    from cosim.master.ssp import write_ssp

    try:
        parameters = parse_assignments(args.param or [])
        built = build_fmus([PLANT.identifier, args.controller], args.fmu_dir)
        fmus = {"plant": built[PLANT.identifier], "controller": built[args.controller]}
        path = write_ssp(args.out, fmus, loop_connections(), h=args.h, t_stop=args.t_stop,
                         parameters=parameters, name=f"{PLANT.identifier}_{args.controller}",
                         description=f"the paper's 3-link arm ({PLANT.identifier}) under {args.controller}, "
                                     "coupled q, qd -> controller, tau -> plant")
    except ArnnCosimError as exc:
        print(f"arnn-cosim export-ssp: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0
