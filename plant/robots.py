"""Robots by name: the arms of the ``example-robot-data`` package, read from where it is installed.

``example-robot-data`` (the ``robots`` extra of this project, installed from the package index by
``setup.sh``) ships the URDF files of many robots; their files are data read in place, not copied
into this project.
:func:`~plant.robots.robot` reads one with :func:`plant.urdf.from_urdf` and the choices of this table:

* ``ur5``: ``ur_description/urdf/ur5_robot.urdf`` (in the package's ``robots/`` folder), tool frame
  ``tool0`` (the flange); 6 revolute joints.
* ``ur10``: ``ur_description/urdf/ur10_robot.urdf``, tool frame ``tool0``; 6 revolute joints.
* ``panda``: ``panda_description/urdf/panda.urdf``, tool frame ``panda_hand_tcp``; 7 revolute
  joints (the fingers locked).
* ``xarm7``: ``xarm_description/urdf/xarm7.urdf``, tool frame ``link_eef``; 7 revolute joints.
* ``kinova`` (Kinova Jaco 2, j2s6s200): ``kinova_description/robots/kinova.urdf``, tool frame
  ``j2s6s200_end_effector``; 6 joints, 1, 4 and 6 continuous.

Choices:

* The Panda: its two finger joints (prismatic, the second a mimic of the first) are locked at
  0.0 m, the gripper closed, and merged into the hand (body 7); the arm has 7 actuated joints, as
  the manufacturer's arm does.  The fingers (2 x 15 g) open symmetrically, by at most 4 cm each,
  so the choice leaves the centre of mass of body 7 where it is and changes its inertia by at
  most 4.8e-5 kg m^2 (0.7 % of its smallest principal moment, 6.5e-3 kg m^2).  Its tool frame is the hand's centre point between the
  fingertips (``panda_hand_tcp``, 0.1034 m beyond the hand), where a grasped payload sits.
* The URs' tool frame is ``tool0``, the flange (ROS-Industrial's tool frame): the UR has no
  gripper in these files.
* The Kinova Jaco 2's fingers are fixed joints in its file (merged into body 6).
* Friction defaults are the files' ``<dynamics>`` values (the Panda's ``damping = 0.003``,
  ``friction = 0``; the others none).
* Every other value is the file's: masses, inertias, limits (the effort limits are the actuator
  limits ``tau_max``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from plant.chain import SerialChain
from plant.errors import ConfigurationError
from plant.urdf import from_urdf

PACKAGE = "example-robot-data"


@dataclass(frozen=True)
class Robot:
    """One row of the table (module docstring)."""

    name: str
    urdf: str
    tool: str
    description: str
    lock: dict[str, float] = field(default_factory=dict)


ROBOTS: dict[str, Robot] = {
    r.name: r for r in (
        Robot("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", "Universal Robots UR5, 6 revolute joints"),
        Robot("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0", "Universal Robots UR10, 6 revolute joints"),
        Robot("panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp",
              "Franka Emika Panda, 7 revolute joints, fingers locked closed",
              {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}),
        Robot("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", "UFactory xArm 7, 7 revolute joints"),
        Robot("kinova", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector",
              "Kinova Jaco 2 (j2s6s200), 6 joints (1, 4 and 6 continuous)"),
    )
}


def robot_names() -> tuple[str, ...]:
    """The names :func:`~plant.robots.robot` knows."""
    return tuple(ROBOTS)


@lru_cache(maxsize=1)
def data_folder() -> Path:
    """The ``robots/`` folder of the installed ``example-robot-data`` package.

    Raises
    ------
    ConfigurationError
        The package is not installed (with the command that installs it).
    """
    from importlib import metadata

    try:
        dist = metadata.distribution(PACKAGE)
    except metadata.PackageNotFoundError:
        raise ConfigurationError(
            f"the named robots come from the package {PACKAGE!r}, which is not installed; "
            f"pip install {PACKAGE} (or give a URDF file: plant.from_urdf(path))") from None
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "robots" in parts and str(f).endswith(".urdf"):
            folder = Path(str(dist.locate_file(Path(*parts[: parts.index("robots") + 1]))))
            if folder.is_dir():
                return folder
    raise ConfigurationError(f"the installed {PACKAGE!r} has no robots/ folder of URDF files; reinstall it "
                             f"(pip install --force-reinstall {PACKAGE})")


def urdf_path(name: str) -> Path:
    """The URDF file of the robot ``name`` (module docstring)."""
    return data_folder() / _entry(name).urdf


def _entry(name: str) -> Robot:
    key = str(name).lower()
    if key not in ROBOTS:
        raise ConfigurationError(f"unknown robot {name!r}; known: {', '.join(ROBOTS)} (or give a URDF file: "
                                 "plant.from_urdf(path))")
    return ROBOTS[key]


def robot(name: str, **values: object) -> SerialChain:
    """The robot ``name`` as a :class:`plant.chain.SerialChain` (module docstring).

    Parameters
    ----------
    name
        One of :func:`robot_names` (case-insensitive).
    **values
        :class:`plant.chain.SerialChain` arguments to change (``payload``, ``F_c``, ``q0``, ...).

    Examples
    --------
    >>> import plant
    >>> ur5 = plant.robot("ur5")  # doctest: +SKIP
    >>> model = plant.derive_model(ur5)  # doctest: +SKIP
    """
    entry = _entry(name)
    return from_urdf(urdf_path(entry.name), tool=entry.tool, lock=entry.lock, name=entry.name, **values)
