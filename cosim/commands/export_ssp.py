"""``arnn-cosim export-ssp``: the plant and a controller, coupled, as one SSP 1.0 file.

Example::

    arnn-cosim export-ssp --out build/ARNNManipulator.ssp --h 1e-5 --t-stop 10 \\
        --param plant.d_amp[1]=0 --param controller.L2[1]=40

The FMUs are taken from ``--fmu-dir`` (default ``build/fmus``, where ``arnn-cosim build`` puts
them) and built there first if missing or out of date (``fmu_src.build_fmu`` reuses an FMU whose
GUID, a hash of everything that determines it, is current); an FMU there that arnn-cosim did not
build is never overwritten (:mod:`cosim.commands.fmu_folder`).  ``--out`` must be an ``.ssp`` file
outside the FMU folder; an existing file is replaced only if arnn-cosim wrote it (recorded beside
it, :func:`cosim.results.ownership.claim_file`) or with ``--force``.

``--robot NAME`` or ``--urdf FILE`` couples that arm's plant FMU with one of its controllers
designed for ``--h`` (default 1 ms; :mod:`cosim.experiments.robot_scenario`), both built into
``<fmu-dir>/<arm>/``::

    arnn-cosim export-ssp --robot ur5 --controller PDServoController --out build/UR5_PD.ssp --t-stop 10
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.commands.robot import add_arm_options
from cosim.commands.arguments import positive_seconds
from cosim.registry import CONTROLLERS, PLANT


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments (no heavy imports here)."""
    parser.add_argument("--out", type=Path, default=Path("build") / "ARNNManipulator.ssp",
                        help="the .ssp file to write (default: %(default)s)")
    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default=None,
                        help="the controller FMU coupled with the plant (default: %(default)s; with --robot or "
                             "--urdf one of the arm's designs, ARNNServoController by default)")
    parser.add_argument("--fmu-dir", type=Path, default=Path("build") / "fmus",
                        help="where the FMUs are, or are built if missing (default: %(default)s)")
    add_arm_options(parser, "couple the plant and a controller of")
    parser.add_argument("--h", type=positive_seconds, default=None,
                        help="communication step in s, written as the OSP fixed-step annotation "
                             "(default: 1e-05; the paper's gains need about 1e-5 s in Jacobi order; with "
                             "--robot or --urdf 0.001, the step the arm's controllers are designed for)")
    parser.add_argument("--t-stop", type=positive_seconds, default=10.0,
                        help="DefaultExperiment stopTime in s (default: %(default)g)")
    parser.add_argument("-p", "--param", action="append", default=None, metavar="INSTANCE.NAME=VALUE",
                        help="a parameter value bound in the SSD, e.g. plant.d_amp[1]=0, plant.d_amp=0 "
                             "(every joint), controller.L2=40 (repeatable; instances: plant, controller)")
    parser.add_argument("--force", action="store_true",
                        help="replace --out although arnn-cosim did not write it")


def check_times(h: float, t_stop: float) -> None:
    """Refuse a step that is not a whole number of nanoseconds (libcosim counts time in integer
    nanoseconds and would step another size) and a stop time that is not a whole number (>= 1) of steps."""
    from cosim.errors import ScenarioError

    ns = h * 1e9
    if round(ns) < 1 or abs(ns - round(ns)) > 1e-6 * ns:
        raise ScenarioError(f"--h {h!r} s is not a whole number of nanoseconds: importers such as libcosim count "
                            f"time in integer nanoseconds and would step {max(round(ns), 0)} ns instead; give a "
                            "step such as 1e-5 or 2.5e-6")
    n = t_stop / h
    if round(n) < 1 or abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise ScenarioError(f"--t-stop {t_stop!r} s is not a whole number of steps of --h {h!r} s (at least one): "
                            f"give --t-stop = N x {h!r}, such as {max(1, round(n)) * h!r}")


def check_out(out: Path, fmu_dir: Path, force: bool) -> None:
    """Refuse an ``--out`` that is not an ``.ssp`` file name, is in the FMU folder, or is a file
    arnn-cosim did not write (without ``--force``); before anything is built."""
    import os

    from cosim.errors import OutputError
    from cosim.results import ownership
    from cosim.results.placement import check_placement

    if out.suffix.lower() != ".ssp":
        raise OutputError(f"--out {out}: an SSP file's name ends in .ssp; give one such as build/ARNNManipulator.ssp")
    check_placement(out.parent, None, "--out's folder")
    if Path(os.path.abspath(out)).is_relative_to(Path(os.path.abspath(fmu_dir))):
        raise OutputError(f"--out {out} is in the FMU folder {fmu_dir}; write the SSP file beside it, such as "
                          "build/ARNNManipulator.ssp")
    if out.is_dir():
        raise OutputError(f"--out {out} is a folder; give the .ssp file to write, such as {out / 'ARNNManipulator.ssp'}")
    if not force and not ownership.may_replace(out):
        raise OutputError(f"--out {out} exists and arnn-cosim did not write it (or it changed since); it is kept: "
                          "choose another --out, or pass --force to replace it")


def coupled_fmus(args, h: float) -> tuple[list[str], object, str, str, int]:
    """What the SSP couples: the model identifiers to build, how to build them (``None``: the
    registry's into ``--fmu-dir``; else the arm's specs and FMU folder), the SSP's name and
    description, and the number of joints.

    With ``--robot`` or ``--urdf``: the robot scenario's plant and ``--controller`` designed for ``h``
    (:mod:`cosim.experiments.robot_scenario`), built into ``<fmu-dir>/<arm>/``."""
    if args.robot is None and args.urdf is None:
        controller = args.controller or "ARNNController"
        return ([PLANT.identifier, controller], None, f"{PLANT.identifier}_{controller}",
                f"the paper's 3-link arm ({PLANT.identifier}) under {controller}, "
                "coupled q, qd -> controller, tau -> plant", 3)
    from cosim.errors import ScenarioError
    from cosim.experiments import robot_scenario as rs

    controller = args.controller or "ARNNServoController"
    if controller not in rs.LOOP_KEYS:
        raise ScenarioError(f"--controller {controller}: the arm's controllers are designed for it; give one of "
                            f"{', '.join(rs.LOOP_KEYS)} with --robot or --urdf")
    chain = rs.arm_of(args.robot, args.urdf)
    sc = rs.tracking(chain, h, None, (controller,))
    plant = rs.plant_identifier(chain)
    build = (rs.specs(sc), rs.fmu_folder(args.fmu_dir, chain))
    return ([plant, controller], build, f"{plant}_{controller}",
            f"the arm {chain.name} ({sc.n} joints, {plant}) under {controller} designed for h = {h:g} s, "
            "coupled q, qd -> controller, tau -> plant", sc.n)


def main(args: argparse.Namespace) -> int:
    """Write the SSP; print its path.  A bad argument is an error before anything is built."""
    from types import SimpleNamespace

    from cosim.commands import robot
    from cosim.commands.fmu_folder import check_fmu_folder
    from cosim.experiments import robot_scenario as rs
    from cosim.experiments.experiment import build_fmus
    from cosim.experiments.parameters import parse_all, resolve
    from cosim.experiments.scenarios import loop_connections
    from cosim.master.ssp import write_ssp
    from cosim.results import ownership
    from cosim.results.output import check_writable

    on_arm = args.robot is not None or args.urdf is not None
    h = args.h if args.h is not None else (1e-3 if on_arm else 1e-5)
    check_times(h, args.t_stop)
    (plant, controller), build, name, description, n = coupled_fmus(args, h)
    coupled = SimpleNamespace(key="ssp", label=controller, controller=controller)
    catalogue = () if build is None else (rs.catalogue_of(build[0], plant),)
    values, notes = resolve(parse_all(args.param or []), [coupled], *catalogue)
    for note in notes:
        print(note, file=sys.stderr)
    parameters = {inst: v for inst, v in values["ssp"].items() if v}
    check_out(args.out, args.fmu_dir, args.force)
    check_fmu_folder(args.fmu_dir if build is None else build[1], [plant, controller])
    check_writable(args.out.parent)
    built = build_fmus([plant, controller], args.fmu_dir) if build is None else robot.build(*build, log=lambda *a, **k: None)
    fmus = {"plant": built[plant], "controller": built[controller]}
    path = write_ssp(args.out, fmus, loop_connections(n), h=h, t_stop=args.t_stop,
                     parameters=parameters, name=name, description=description)
    ownership.claim_file(path, "export-ssp")
    print(path)
    return 0
