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
import sys
from pathlib import Path

from cosim.commands.run import positive_seconds
from cosim.registry import CONTROLLERS, PLANT


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments (no heavy imports here)."""
    parser.add_argument("--out", type=Path, default=Path("build") / "ARNNManipulator.ssp",
                        help="the .ssp file to write (default: %(default)s)")
    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default="ARNNController",
                        help="the controller FMU coupled with the plant (default: %(default)s)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are, or are built if missing (default: %(default)s)")
    parser.add_argument("--h", type=positive_seconds, default=1e-5,
                        help="communication step in s, written as the OSP fixed-step annotation "
                             "(default: %(default)g; the paper's gains need about 1e-5 s in "
                             "Jacobi order)")
    parser.add_argument("--t-stop", type=positive_seconds, default=10.0,
                        help="DefaultExperiment stopTime in s (default: %(default)g)")
    parser.add_argument("-p", "--param", action="append", default=None, metavar="INSTANCE.NAME=VALUE",
                        help="a parameter value bound in the SSD, e.g. plant.d_amp[1]=0, plant.d_amp=0 "
                             "(every joint), controller.L2=40 (repeatable; instances: plant, controller)")


def main(args: argparse.Namespace) -> int:
    """Write the SSP; print its path.  A bad argument is an error before anything is built."""
    from types import SimpleNamespace

    from cosim.experiments.experiment import build_fmus
    from cosim.experiments.parameters import parse_all, resolve
    from cosim.experiments.scenarios import loop_connections
    from cosim.master.ssp import write_ssp
    from cosim.results.output import check_writable

    coupled = SimpleNamespace(key="ssp", label=args.controller, controller=args.controller)
    values, notes = resolve(parse_all(args.param or []), [coupled])
    for note in notes:
        print(note, file=sys.stderr)
    parameters = {inst: v for inst, v in values["ssp"].items() if v}
    check_writable(args.out.parent)
    built = build_fmus([PLANT.identifier, args.controller], args.fmu_dir)
    fmus = {"plant": built[PLANT.identifier], "controller": built[args.controller]}
    path = write_ssp(args.out, fmus, loop_connections(), h=args.h, t_stop=args.t_stop,
                     parameters=parameters, name=f"{PLANT.identifier}_{args.controller}",
                     description=f"the paper's 3-link arm ({PLANT.identifier}) under {args.controller}, "
                                 "coupled q, qd -> controller, tau -> plant")
    print(path)
    return 0
