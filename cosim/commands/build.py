"""``arnn-cosim build``: generate, compile and package every FMU of the project.

The FMUs are the models of :mod:`cosim.registry` (the plant, the controllers and their servo
variants), each built from its spec builder with the paper's values.  An FMU whose spec hash
matches the one already in the output folder is not rebuilt (``--force`` rebuilds); an FMU there
that arnn-cosim did not build is never overwritten (:mod:`cosim.commands.fmu_folder`).  ``--fmi-version 3`` builds
FMI 3.0 Co-Simulation FMUs (array variables, adjoint derivatives; :mod:`fmu_src.fmi3`) into
``build/fmus3`` by default instead of the FMI 2.0 ones in ``build/fmus``.  Exit status 0 when
every FMU was built, 1 otherwise.

``--robot NAME`` or ``--urdf FILE`` builds a robot arm's FMUs instead: its plant
(``ManipulatorPlant_<arm>``) and the robot scenario's three controller designs for 1 ms
(:mod:`cosim.experiments.robot_scenario`), into ``<out>/<arm>/``, the folder where ``arnn-cosim
run``, ``sweep`` and ``export-ssp`` with the same ``--robot`` / ``--urdf`` and ``--fmu-dir <out>``
look for them (and reuse them while their spec is unchanged)::

    arnn-cosim build --robot ur5          # build/fmus/ur5/, minutes of gcc once
    arnn-cosim build --urdf my_arm.urdf   # build/fmus/<the URDF's robot name>/

Those FMUs are FMI 2.0, the version the master couples; an unknown robot name, a missing or
malformed URDF file and a URDF the plant refuses end the command (status 2) before anything is built.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cosim.commands.robot import add_arm_options

#: The default output folder (of the FMI 2.0 FMUs; the FMI 3.0 ones go to build/fmus3).
DEFAULT_OUT = Path("build") / "fmus"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``build`` arguments (no heavy imports here)."""
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT,
                        help="folder for the .fmu files (default: build/fmus; with --fmi-version 3 "
                             "the default is build/fmus3)")
    parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                        help="FMI version of the FMUs: 2 (default) or 3 (FMI 3.0 Co-Simulation)")
    parser.add_argument("--force", action="store_true",
                        help="rebuild even when an FMU with the same spec hash is already there")
    parser.add_argument("--keep-sources", type=Path, default=None, metavar="DIR",
                        help="also keep each FMU's generated sources and binary in DIR/<id>/")
    add_arm_options(parser, "build the FMUs (plant and controllers, into OUT/<arm>/) of")


def robot_main(args: argparse.Namespace) -> int:
    """``build --robot NAME`` / ``--urdf FILE``: the arm's plant FMU and the robot scenario's
    controller FMUs, those ``run --robot`` / ``--urdf`` builds, into ``<out>/<arm>/``; 0 when built."""
    from cosim.commands import robot
    from cosim.errors import ScenarioError
    from cosim.experiments import robot_scenario as rs

    if getattr(args, "fmi_version", 2) != 2:
        raise ScenarioError("--robot and --urdf build the robot scenario's FMI 2.0 FMUs, the version the master "
                            "couples; leave out --fmi-version 3 (or build the paper arm's FMI 3.0 FMUs without "
                            "--robot and --urdf)")
    chain = rs.arm_of(args.robot, args.urdf)
    sc = rs.tracking(chain, None, None, rs.controller_identifiers(None))
    folder = rs.fmu_folder(args.out, chain)
    built = robot.build(rs.specs(sc), folder, force=args.force, keep_sources=args.keep_sources, what="--out")
    for ident, path in built.items():
        print(f"{ident:24s} {path}")
    return 0


def main(args: argparse.Namespace) -> int:
    """Build every FMU into ``args.out``; print one line per FMU; 0 if all were built."""
    from cosim.registry import MODELS
    from fmu_src.package import build_fmu

    from cosim.commands.fmu_folder import check_fmu_folder

    if getattr(args, "robot", None) is not None or getattr(args, "urdf", None) is not None:
        return robot_main(args)
    version = getattr(args, "fmi_version", 2)
    out = Path("build") / "fmus3" if version == 3 and args.out == DEFAULT_OUT else args.out
    check_fmu_folder(out, [entry.identifier for entry in MODELS.values()], what="--out")
    missing: list[str] = []
    for entry in MODELS.values():
        t0 = time.perf_counter()
        try:
            spec = entry.spec()
        except (ImportError, AttributeError) as exc:
            missing.append(f"{entry.label} ({entry.builder}: {exc})")
            continue
        keep = None if args.keep_sources is None else args.keep_sources / spec.model_identifier
        path = build_fmu(spec, out, build_dir=keep, force=args.force, fmi_version=version)
        print(f"{spec.model_identifier:24s} {path}  ({time.perf_counter() - t0:.1f} s)")
    if missing:
        print("not built, their spec is not available:")
        for m in missing:
            print(f"  {m}")
        return 1
    return 0
