"""``arnn-cosim export-fmu``: the controlled robot as one Co-Simulation FMU.

Example::

    arnn-cosim export-fmu --controller arnn-servo --trajectory inputs --fmi-version 3

builds ``build/fmus3/ARNNServoControllerTrajectoryInputsManipulatorPlantLoop.fmu``: the plant and
the controller in one FMU (:mod:`fmu_src.closed_loop`), the controller sampled every ``h_control``
(a parameter, default the controller's 1e-5 s; a ``doStep`` may be any multiple of it), every
parameter under its own name (``plant.m[3]``, ``controller.L2[1]``), outputs ``q``, ``qd``,
``tau`` and every other signal of the two (``controller.z1[1]``, ``plant.energy``, ...).  The arm
is the paper's, a named robot (``--robot ur5``) or a URDF file (``--urdf FILE``); the controller any of
:mod:`cosim.registry`, built for the arm's number of joints.  The FMU goes into ``--fmu-dir``
(default ``build/fmus``, ``build/fmus3`` for FMI 3.0), cached by spec hash like every FMU there;
with ``--trajectory inputs`` and an arm with position limits (a URDF arm), a desired position
``q_d[i]`` beyond joint ``i``'s limits is refused by the FMU with an error naming it;
an FMU there that arnn-cosim did not build is never overwritten (:mod:`cosim.commands.fmu_folder`).
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

from cosim.commands.robot import add_arm_options
from cosim.registry import CONTROLLERS, MODELS

#: The default FMU folder (FMI 2.0; FMI 3.0: build/fmus3), as ``arnn-cosim build``'s.
DEFAULT_DIR = Path("build") / "fmus"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the subcommand's arguments (no heavy imports here)."""
    names = sorted(MODELS[c].cli_name for c in CONTROLLERS)
    parser.add_argument("--controller", default="ARNNController", metavar="NAME",
                        help=f"the controller inside (default: %(default)s; one of {', '.join(names)})")
    add_arm_options(parser, "export the closed loop of (default: the paper's 3-link arm)")
    parser.add_argument("--trajectory", choices=("paper", "inputs"), default="paper",
                        help="the desired trajectory: the paper's sinusoid inside (default) or inputs "
                             "q_d, qd_d, qdd_d per joint, held over the communication step")
    parser.add_argument("--scheme", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                        help="the exchange of the loop inside, as a master's (default: %(default)s)")
    parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                        help="FMI version of the FMU: 2 (default) or 3")
    parser.add_argument("--fmu-dir", type=Path, default=DEFAULT_DIR,
                        help="folder of the FMU (default: build/fmus; with --fmi-version 3 build/fmus3)")
    parser.add_argument("--force", action="store_true",
                        help="rebuild even when an FMU with the same spec hash is already there")


def loop_spec(controller: str, robot: str | None = None, urdf: str | Path | None = None,
              trajectory: str = "paper", scheme: str = "gauss-seidel"):
    """The :class:`fmu_src.spec.ModelSpec` of the closed loop of an arm under ``controller``.

    The arm is the paper's when neither ``robot`` (a name of :func:`plant.robot_names`) nor
    ``urdf`` (a URDF file) is given, as ``--robot`` / ``--urdf`` of the other commands.

    Raises
    ------
    ScenarioError
        An unknown controller or robot name, or a URDF file that is missing.
    plant.errors.UrdfError
        A URDF the plant refuses.
    """
    import plant
    from controller import fmu_spec
    from cosim import registry
    from cosim.errors import ScenarioError
    from cosim.experiments.robot_scenario import arm_of
    from fmu_src.closed_loop import closed_loop_spec

    known = {**{c: c for c in registry.CONTROLLERS}, **{m.cli_name: c for c, m in registry.CONTROLLERS.items()}}
    if controller not in known:
        raise ScenarioError(f"--controller {controller!r} is not a controller; give one of "
                            f"{', '.join(sorted(m.cli_name for m in registry.CONTROLLERS.values()))}")
    entry = registry.CONTROLLERS[known[controller]]
    paper = robot is None and urdf is None
    if paper:
        model = plant.paper_arm()
        plant_spec = registry.spec(registry.PLANT.identifier)
    else:
        chain = arm_of(robot, urdf)
        model = plant.derive_model(chain)
        plant_spec = plant.manipulator_spec(model)
    n = model.n
    ident = entry.identifier
    if ident.startswith("Backstepping"):  # the exact model of this arm
        ctrl = fmu_spec.backstepping_spec(model, servo=ident.endswith("ServoController"), trajectory=trajectory)
    else:
        ctrl = fmu_spec.controller_spec(ident, n=n, trajectory=trajectory)
    name = None
    if not paper:  # the arm in the identifier, so loops of different arms do not share a file name
        stem = re.sub(r"[^A-Za-z0-9]+", " ", str(robot).lower() if robot is not None else Path(urdf).stem)
        name = (f"{ctrl.model_identifier}{''.join(w.capitalize() for w in stem.split())}Loop"
                + ("Jacobi" if scheme == "jacobi" else ""))
        if not re.match(r"^[A-Za-z_]", name):
            name = "Loop" + name
    limits = {}
    if trajectory == "inputs" and not paper:  # a desired position beyond a joint limit is refused
        limits = {f"q_d[{i}]": (j.lower, j.upper) for i, j in enumerate(chain.joints, start=1)
                  if math.isfinite(j.lower) and math.isfinite(j.upper)}
    return closed_loop_spec(plant_spec, ctrl, scheme=scheme, model_identifier=name, input_limits=limits)


def main(args: argparse.Namespace) -> int:
    """Build the FMU; print its path."""
    from cosim.commands.fmu_folder import check_fmu_folder
    from fmu_src.package import build_fmu

    out = Path("build") / "fmus3" if args.fmi_version == 3 and args.fmu_dir == DEFAULT_DIR else args.fmu_dir
    spec = loop_spec(args.controller, args.robot, args.urdf, args.trajectory, args.scheme)
    check_fmu_folder(out, [spec.model_identifier], what="--fmu-dir")
    print(build_fmu(spec, out, force=args.force, fmi_version=args.fmi_version))
    return 0
