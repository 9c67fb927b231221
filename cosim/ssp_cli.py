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

#: Controllers that can be exported with the plant (model identifier -> spec function).
CONTROLLERS = {
    "ARNNController": "arnn_spec",
    "RBFNNController": "rbfnn_spec",
    "BacksteppingController": "backstepping_spec",
    "PDController": "pd_spec",
}
PLANT = "ManipulatorPlant"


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


def _fmus(controller_id: str, fmu_dir: Path) -> dict[str, Path]:
    import controller.fmu_spec as controller_specs
    import plant
    from fmu_src import build_fmu
    from plant.fmu_spec import manipulator_spec

    specs = {
        "plant": lambda: manipulator_spec(plant.paper_arm()),
        "controller": getattr(controller_specs, CONTROLLERS[controller_id]),
    }
    return {inst: Path(build_fmu(make(), fmu_dir)) for inst, make in specs.items()}


def main(args: argparse.Namespace) -> int:
    """Write the SSP; print its path.  Exit status 2 with a message on a bad argument."""
    from cosim.errors import CosimError
    from cosim.ssp import loop_connections, parse_assignments, write_ssp
    from fmu_src.errors import BuildError

    try:
        parameters = parse_assignments(args.param or [])
        fmus = _fmus(args.controller, args.fmu_dir)
        path = write_ssp(args.out, fmus, loop_connections(), h=args.h, t_stop=args.t_stop,
                         parameters=parameters, name=f"{PLANT}_{args.controller}",
                         description=f"the paper's 3-link arm ({PLANT}) under {args.controller}, "
                                     "coupled q, qd -> controller, tau -> plant")
    except (CosimError, BuildError) as exc:
        print(f"arnn-cosim export-ssp: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0
