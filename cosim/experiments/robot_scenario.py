"""The robot scenario on the command line: a named arm or a URDF file, its plant FMU and its controllers.

``arnn-cosim run``, ``sweep`` and ``export-ssp`` take ``--robot NAME`` (:func:`plant.robot_names`)
or ``--urdf FILE`` (:func:`plant.from_urdf`) instead of the paper's 3-link arm.  What they then
run is the scenario of :func:`controller.robot_tracking.tracking_scenario`: the reference inside
the joint limits, the servo-rate designs for ``h`` (default 1 ms) with the URDF's effort limits
as the actuator limits, and a payload step at the tool frame.  This module turns it into the
data the commands already run (:class:`~cosim.experiments.closed_loop.ClosedLoop`,
:class:`~cosim.experiments.scenarios.Scenario`), its FMU specs and figures; :mod:`cosim.commands.robot`
builds and runs it.

Choices, and why:

* The FMUs of an arm are built into ``<fmu-dir>/<arm>/`` (:func:`fmu_folder`): the plant as
  ``ManipulatorPlant_<arm>``, the controllers under their own identifiers (their specs carry the
  arm's joint count, designs and model), so they never replace the paper arm's FMUs of the same
  identifiers in ``<fmu-dir>/``.
* A run shorter than the scenario's 10 s keeps its payload step inside the run: at
  ``min(5 s, t_stop / 2)`` (:func:`payload_time`).
* The loops record every communication point (``record_every = 1``): at 1 ms a 10 s run is
  10 001 rows, and the verdict (:func:`cosim.studies.verdict.judge`) reads the recorded torque.
"""

from __future__ import annotations

from pathlib import Path

from cosim.errors import ScenarioError
from cosim.experiments.closed_loop import ClosedLoop
from cosim.experiments.scenarios import Scenario
from cosim.master.events import ParameterEvent

#: Command-line names of the controllers the robot scenario designs, -> model identifiers.
CONTROLLERS = {"arnn-servo": "ARNNServoController", "pd-servo": "PDServoController",
               "backstepping-servo": "BacksteppingServoController"}
#: Loop keys of the robot scenario's controllers.
LOOP_KEYS = {"ARNNServoController": "arnn_servo", "PDServoController": "pd_servo",
             "BacksteppingServoController": "backstepping_servo"}


def arm_of(robot: str | None, urdf: str | Path | None):
    """The :class:`plant.SerialChain` of ``--robot NAME`` or ``--urdf FILE`` (exactly one given).

    Raises
    ------
    ScenarioError
        Both or neither given, an unknown robot name (with the known ones), a URDF path that is
        not a file.
    plant.errors.UrdfError, controller.errors.ParameterError
        A URDF the plant refuses (:func:`plant.from_urdf`: the joint or link and what to do).
    """
    import plant

    if (robot is None) == (urdf is None):
        raise ScenarioError("give one arm: --robot NAME or --urdf FILE, not both")
    if robot is not None:
        names = plant.robot_names()
        if str(robot).lower() not in names:
            raise ScenarioError(f"--robot {robot!r} is not a robot this package names; give one of "
                                f"{', '.join(names)}, or the arm's URDF file with --urdf FILE")
        return plant.robot(robot)
    path = Path(urdf)
    if not path.is_file():
        raise ScenarioError(f"--urdf {path}: no such file; give the path of the arm's .urdf file "
                            f"(or a named robot: --robot {plant.robot_names()[0]})")
    check_xml(path)
    return plant.from_urdf(path)


def check_xml(path: Path) -> None:
    """Refuse a file that is not well-formed XML with a ``<robot>`` root, with where and what to do,
    before the URDF reader sees it (its message for a broken file names only the missing piece)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise ScenarioError(f"--urdf {path}: not well-formed XML ({e}); repair the file, or generate it again "
                            "(xacro arm.urdf.xacro > arm.urdf for a xacro description)") from None
    except OSError as e:
        raise ScenarioError(f"--urdf {path}: cannot be read ({e.strerror}); check its permissions") from None
    if root.tag != "robot":
        raise ScenarioError(f"--urdf {path}: its root element is <{root.tag}>, not <robot>: it is not a URDF file; "
                            "give the arm's .urdf file")


def payload_time(t_stop: float) -> float:
    """When the payload appears (s): the scenario's 5 s, or half a shorter run (module docstring)."""
    from controller.robot_tracking import PAYLOAD_TIME

    return min(PAYLOAD_TIME, 0.5 * float(t_stop))


def controller_identifiers(names) -> tuple[str, ...]:
    """Model identifiers of the ``--controllers`` names of the robot scenario (default: all three)."""
    if not names:
        return tuple(CONTROLLERS.values())
    bad = [n for n in names if n not in CONTROLLERS]
    if bad:
        raise ScenarioError(f"--controllers {' '.join(bad)}: the robot scenario designs "
                            f"{', '.join(CONTROLLERS)} for the arm; choose among them")
    return tuple(dict.fromkeys(CONTROLLERS[n] for n in names))


def tracking(chain, h: float | None, t_stop: float | None, controllers: tuple[str, ...]):
    """The :class:`controller.robot_tracking.RobotTracking` of ``chain`` for the command's ``h``
    and ``t_stop`` (defaults: the scenario's 1 ms and 10 s)."""
    from controller.robot_tracking import H, T_STOP, tracking_scenario

    t_stop = T_STOP if t_stop is None else float(t_stop)
    return tracking_scenario(chain, h=H if h is None else float(h), payload_time=payload_time(t_stop),
                             t_stop=t_stop, controllers=controllers)


def plant_identifier(chain) -> str:
    """The plant FMU's model identifier of ``chain``: ``ManipulatorPlant_<arm name>``."""
    return "ManipulatorPlant_" + "".join(ch if ch.isalnum() else "_" for ch in str(chain.name))


def fmu_folder(fmu_dir: str | Path, chain) -> Path:
    """Where the FMUs of ``chain`` are built: ``<fmu_dir>/<arm name>/`` (module docstring)."""
    return Path(fmu_dir) / plant_identifier(chain).removeprefix("ManipulatorPlant_")


def loops(sc) -> tuple[ClosedLoop, ...]:
    """The closed loops of the robot scenario ``sc`` (a ``RobotTracking``), one per designed controller."""
    from cosim import registry

    t, inst, name, value = sc.payload_event
    events = (ParameterEvent(t, inst, name, value),) if value > 0 else ()
    out = []
    for ident in sc.controllers:
        label = registry.controller(ident).label.replace("(servo variant)", f"servo design, {sc.h * 1e3:g} ms")
        out.append(ClosedLoop(LOOP_KEYS[ident], label, ident, plant=plant_identifier(sc.chain), n_joints=sc.n,
                              plant_parameters=sc.plant_parameters, controller_parameters=sc.controllers[ident],
                              events=events))
    return tuple(out)


def scenario(sc) -> Scenario:
    """The robot scenario ``sc`` as a :class:`~cosim.experiments.scenarios.Scenario` of ``arnn-cosim run``."""
    t, _, _, mass = sc.payload_event
    title = (f"{sc.n} joints tracking inside their limits at h = {sc.h * 1e3:g} ms"
             + (f", +{mass:g} kg at the tool at {t:g} s" if mass > 0 else ""))
    return Scenario(sc.chain.name, title, "The servo-rate designs within the URDF's effort limits.", loops(sc),
                    t_stop=sc.t_stop, h=sc.h, transient=min(sc.transient, 0.5 * sc.t_stop), record_every=1,
                    n_joints=sc.n)


def specs(sc) -> dict[str, object]:
    """Model identifier -> :class:`fmu_src.spec.ModelSpec` of the robot scenario's FMUs."""
    by_role = sc.specs(tuple(sc.controllers), plant_identifier(sc.chain))
    return {spec.model_identifier: spec for spec in by_role.values()}


def catalogue_of(model_specs, plant: str):
    """A :func:`cosim.experiments.parameters.resolve` catalogue for the arm's FMUs: the paper
    plant's identifier reads the arm's plant ``plant`` (``-p plant.m[6]=4`` sets the arm's)."""
    from cosim import registry
    from cosim.experiments.parameters import Catalogue

    def catalogue(identifier: str):
        ident = plant if identifier == registry.PLANT.identifier else identifier
        if ident not in model_specs:
            raise ScenarioError(f"{identifier!r} is not among the robot scenario's FMUs ({', '.join(model_specs)})")
        return Catalogue.of_spec(model_specs[ident])

    return catalogue


def arm_figures(results, scen: Scenario, folder: Path) -> list[Path]:
    """``<arm>_{tracking,errors,torques}.png`` (:mod:`cosim.experiments.plots`), and ``_yhat`` when
    a run has a network.  The paper scenarios' learning figure is left out: its true term is
    computed from the planar arm's parameters (:mod:`cosim.experiments.learning`)."""
    from cosim.experiments.metrics import tracking_error
    from cosim.experiments.plots import joints_figure, save_figure, torque_peak

    def signal(name: str):
        return lambda r, j: r[f"controller.{name}[{j}]"] if f"controller.{name}[{j}]" in r else None

    kinds = (("tracking", lambda r, j: r[f"plant.q[{j}]"], "q [rad], joint", "position tracking", signal("q_d"),
              False, None),
             ("errors", lambda r, j: tracking_error(r, j), "e [rad], joint", "tracking errors e = q_d - q", None,
              False, None),
             ("torques", signal("tau"), "tau [N m], joint", "control torques", None, True, torque_peak),
             ("yhat", signal("y_hat"), "y_hat [N m], joint", "approximation function y_hat (35)", None, True, None))
    written = []
    for kind, sig, ylabel, what, ref, clip, peak in kinds:
        fig = joints_figure(results, sig, scen.n_joints, ylabel, f"{scen.name}: {what}", ref, scen.t_stop, clip, peak)
        if fig is not None:
            written.append(save_figure(fig, folder / f"{scen.name}_{kind}.png"))
    return written
