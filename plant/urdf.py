"""A URDF file as a :class:`plant.chain.SerialChain`: the front door of the spatial plant.

The file is read by ``yourdfpy`` (a maintained URDF parser; no meshes are loaded) and reduced
to a fixed-base serial chain of its actuated joints:

* The **base** is the URDF's root link (the one link that is no joint's child).  Links rigidly
  attached to it do not move and carry no dynamics.
* The **tool** link (argument ``tool``; default: the child link of the last actuated joint, the
  flange) fixes the chain: its actuated joints are those on the path from the base to it, in
  order.  The tool frame is where the payload sits.
* **Fixed joints** are merged: every link rigidly attached (through fixed or locked joints) to the
  child link of actuated joint ``k`` becomes part of body ``k`` (its mass, centre of mass and
  inertia added, :func:`plant.chain.merge_bodies`), wherever it hangs, on the path or on a side
  branch; the placements of fixed joints on the path fold into the next joint's placement.
* **Locked joints** (argument ``lock={"joint": position}``) are treated as fixed at the given
  position: the way to drop a gripper's fingers or any joint the plant should not have.
* **Continuous** joints are revolute joints without position limits (their ``<limit>`` element,
  if any, gives velocity and effort only, as the URDF specification says).
* **Limits** (position, velocity, effort) become plant data on :class:`plant.chain.Joint`; the
  effort limits are the actuator limits ``tau_max``.  An absent ``<limit>`` (or one without
  ``lower`` and ``upper``), or a zero velocity or effort (written by some exporters for
  "unknown"), reads as "no limit" (``inf``), with a note; ``lower >= upper`` is refused (the joint
  cannot move: lock it).
* **Friction**: ``<dynamics friction= damping=>`` become the defaults of ``F_c`` and ``F_v``.
* **Missing inertials**: a link without ``<inertial>`` is massless (the URDF specification's
  reading, and Pinocchio's), with a note; a joint that then moves no mass at all makes ``M``
  singular and is refused.

Refused, each with a message naming the joint or link and what to do: a file that is not
readable URDF; several root links; ``floating`` or ``planar`` joints (the plant is a fixed-base
arm); a ``mimic`` joint that is not locked (the plant has no coupled joints); an actuated joint
off the path from the base to the tool (a branched tree: lock the branch or choose another
tool); an ``<inertial>`` without ``<mass>`` or ``<inertia>``; a non-physical inertia (negative
mass, not positive semi-definite, triangle inequality violated; :class:`plant.chain.Body`),
before anything is built.
"""

from __future__ import annotations

import io
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant.chain import Body, Frame, Joint, SerialChain, merge_bodies
from plant.errors import UrdfError

ACTUATED = ("revolute", "continuous", "prismatic")
REFUSED = ("floating", "planar")


def _load(path: Path):
    try:  # local: yourdfpy (with trimesh) takes about a second to import; only URDF reading needs it
        import yourdfpy
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise UrdfError(f"reading URDF needs yourdfpy ({exc}); pip install yourdfpy") from None
    if not path.is_file():
        raise UrdfError(f"URDF file {str(path)!r} does not exist; give the path of a .urdf file")
    # yourdfpy logs (instead of raising) when it falls back to its lenient XML parser; a file it
    # must recover is refused here, so the user never gets a silently different robot
    log = logging.getLogger("yourdfpy")
    buffer = io.StringIO()
    handler = logging.StreamHandler(buffer)
    handler.setLevel(logging.WARNING)
    log.addHandler(handler)
    propagate, log.propagate = log.propagate, False
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:  # yourdfpy raises many kinds for a bad file; report them as one
        raise UrdfError(f"{path}: not a readable URDF file ({type(exc).__name__}: {exc})") from None
    finally:
        log.removeHandler(handler)
        log.propagate = propagate
    if "Using different parsing approach" in buffer.getvalue():
        raise UrdfError(f"{path}: not well-formed XML ({buffer.getvalue().splitlines()[0]}); fix the file")
    if urdf.robot is None or not urdf.robot.links:
        raise UrdfError(f"{path}: no <robot> with links in the file")
    return urdf.robot


def _transform(origin) -> np.ndarray:
    return np.eye(4) if origin is None else np.asarray(origin, dtype=float)


def _motion(joint, position: float) -> np.ndarray:
    """The transform of a (locked) actuated joint's motion at ``position``."""
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), float)
    axis = axis / np.linalg.norm(axis)
    T = np.eye(4)
    if joint.type == "prismatic":
        T[:3, 3] = axis * position
    else:
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        T[:3, :3] = np.eye(3) + math.sin(position) * K + (1 - math.cos(position)) * (K @ K)
    return T


def _link_body(link, path: Path) -> tuple[Body, bool]:
    """The link's inertial data in the link frame, and whether it had any."""
    inertial = link.inertial
    if inertial is None:
        return Body(link.name), False
    if inertial.mass is None:
        raise UrdfError(f"{path}: link {link.name!r} has an <inertial> without <mass>; give <mass value=...>")
    if inertial.inertia is None:
        raise UrdfError(f"{path}: link {link.name!r} has an <inertial> without <inertia>; give "
                        "<inertia ixx= ixy= ixz= iyy= iyz= izz=>")
    T = _transform(inertial.origin)
    R = T[:3, :3]
    I = np.asarray(inertial.inertia, float)
    # checked as written (in its own frame) first, so the message is about the file's numbers
    Body.from_matrix(link.name, float(inertial.mass), T[:3, 3], I)
    return Body.from_matrix(link.name, float(inertial.mass), T[:3, 3], R @ I @ R.T), True


def _limits(joint, notes: list[str]) -> dict[str, float]:
    """Position, velocity and effort limits of an actuated joint (module docstring)."""
    lim = joint.limit
    out = {"lower": -math.inf, "upper": math.inf, "velocity": math.inf, "effort": math.inf}
    if lim is None:
        notes.append(f"joint {joint.name!r} has no <limit>: no position, velocity or effort limits")
        return out
    if joint.type != "continuous":
        if lim.lower is None or lim.upper is None:
            notes.append(f"joint {joint.name!r}: <limit> without lower and upper: no position limits")
        elif lim.lower < lim.upper:
            out["lower"], out["upper"] = float(lim.lower), float(lim.upper)
        else:
            raise UrdfError(
                f"joint {joint.name!r} has position limits lower = {lim.lower}, upper = {lim.upper}: it cannot "
                f"move; lock it (lock={{{joint.name!r}: {lim.lower}}}) or give lower < upper")
    for attr in ("velocity", "effort"):
        value = getattr(lim, attr)
        if value is None or not value > 0:
            notes.append(f"joint {joint.name!r}: {attr} limit {value} read as no limit")
        else:
            out[attr] = float(value)
    return out


def _dynamics(joint) -> tuple[float, float]:
    d = joint.dynamics
    if d is None:
        return 0.0, 0.0
    return (float(d.friction) if d.friction is not None else 0.0,
            float(d.damping) if d.damping is not None else 0.0)


@dataclass(frozen=True)
class _Tree:
    """The URDF's kinematic tree, checked, with the joints ``lock`` holds fixed."""

    path: Path
    links: dict
    by_child: dict
    children: dict
    root: str
    lock: dict

    @classmethod
    def of(cls, path: Path, robot, lock: dict) -> _Tree:
        """Check the joints (types, links, ``lock``'s names) and that they form one tree."""
        links = {link.name: link for link in robot.links}
        joints = {j.name: j for j in robot.joints}
        unknown = sorted(set(lock) - set(joints))
        if unknown:
            raise UrdfError(f"{path}: lock names joints {unknown} that the file does not have; its joints: "
                            f"{sorted(joints)}")
        for j in robot.joints:
            _check_joint(path, j, links)
        by_child = {}
        for j in robot.joints:
            if j.child in by_child:
                raise UrdfError(f"{path}: link {j.child!r} is the child of two joints ({by_child[j.child].name!r}, "
                                f"{j.name!r}); a URDF is a tree")
            by_child[j.child] = j
        roots = [lk for lk in links if lk not in by_child]
        if len(roots) != 1:
            raise UrdfError(f"{path}: {len(roots)} root links {roots}; a URDF has exactly one (the base)")
        children: dict[str, list] = {lk: [] for lk in links}
        for j in robot.joints:
            children[j.parent].append(j)
        tree = cls(path, links, by_child, children, roots[0], lock)
        for j in robot.joints:
            if j.mimic is not None and tree.actuated(j):
                raise UrdfError(
                    f"{path}: joint {j.name!r} mimics joint {j.mimic.joint!r}; the plant has no coupled joints: "
                    f"lock it at a position (lock={{{j.name!r}: value}}), and its leader too if that is not "
                    "an arm joint")
        return tree

    def actuated(self, j) -> bool:
        """Whether joint ``j`` is one of the plant's joints (actuated and not locked)."""
        return j.type in ACTUATED and j.name not in self.lock

    def path_to(self, link: str) -> list:
        """The joints from the base to ``link``, in order."""
        out = []
        while link != self.root:
            j = self.by_child[link]
            out.append(j)
            link = j.parent
        return out[::-1]

    def fixed_transform(self, j) -> np.ndarray:
        """The placement of a fixed joint, or of a locked one at its lock position."""
        T = _transform(j.origin)
        if j.type != "fixed":  # locked
            T = T @ _motion(j, float(self.lock[j.name]))
        return T

    def rigid_subtree(self, link: str, T_link: np.ndarray, found: list) -> None:
        """Append ``(link, transform)`` for ``link`` and every link rigidly attached to it."""
        found.append((link, T_link))
        for j in self.children[link]:
            if not self.actuated(j):
                self.rigid_subtree(j.child, T_link @ self.fixed_transform(j), found)

    def serial_path(self, robot, tool: str | None) -> tuple[str, list, list]:
        """The tool link, the joints from the base to it, and the actuated ones among them;
        refused when an actuated joint is off that path."""
        path = self.path
        all_actuated = [j for j in robot.joints if self.actuated(j)]
        if not all_actuated:
            raise UrdfError(f"{path}: no actuated (revolute, continuous or prismatic) joint that is not locked")
        if tool is None:
            # the deepest actuated joint: the one whose path from the base has the most actuated joints
            last = max(all_actuated, key=lambda j: sum(self.actuated(x) for x in self.path_to(j.child)))
            tool = last.child
        if tool not in self.links:
            raise UrdfError(f"{path}: tool link {tool!r} is not in the file; its links: {sorted(self.links)}")
        chain_path = self.path_to(tool)
        on_path = [j for j in chain_path if self.actuated(j)]
        off_path = [j.name for j in all_actuated if j not in on_path]
        if off_path:
            raise UrdfError(
                f"{path}: actuated joints {off_path} are not between the base {self.root!r} and the tool link "
                f"{tool!r} (a branched tree); the plant is a serial chain: lock them (lock={{name: position, ...}}) "
                "or choose a tool link beyond them (tool=...)")
        if not on_path:
            raise UrdfError(f"{path}: no actuated joint between the base {self.root!r} and the tool link {tool!r}")
        return tool, chain_path, on_path

    def placements(self, chain_path: list) -> tuple[list[np.ndarray], np.ndarray]:
        """Each actuated joint's placement in the previous body's frame (the fixed transforms
        between consecutive actuated joints composed), and the tool's in the last body's."""
        placements = []
        T = np.eye(4)
        for j in chain_path:
            if self.actuated(j):
                placements.append(T @ _transform(j.origin))
                T = np.eye(4)
            else:
                T = T @ self.fixed_transform(j)
        return placements, T

    def body(self, j, k: int, notes: list[str], massless: list[str]) -> Body:
        """Body ``k``: the child link of actuated joint ``j`` merged with the links rigidly attached to it."""
        parts: list = []
        self.rigid_subtree(j.child, np.eye(4), parts)
        bodies = []
        for link_name, T_link in parts:
            body, had = _link_body(self.links[link_name], self.path)
            if not had:
                massless.append(link_name)
            bodies.append(body.moved(T_link[:3, :3], T_link[:3, 3]))
        merged = [p[0] for p in parts]
        if len(merged) > 1:
            notes.append(f"body {k + 1} merges the links {merged} (fixed or locked joints)")
        return merge_bodies("+".join(merged), bodies)


def _check_joint(path: Path, j, links: dict) -> None:
    """Refuse a joint of a refused or unknown type, or one naming a link the file lacks."""
    if j.type in REFUSED:
        raise UrdfError(
            f"{path}: joint {j.name!r} is {j.type!r}: the plant is a fixed-base arm, it has no {j.type} "
            "joints; remove that joint (attach its child to the world) or make it type='fixed'")
    if j.type not in ACTUATED + ("fixed",):
        raise UrdfError(f"{path}: joint {j.name!r} has unknown type {j.type!r}; use one of "
                        "revolute, continuous, prismatic, fixed")
    if j.parent not in links or j.child not in links:
        raise UrdfError(f"{path}: joint {j.name!r} connects {j.parent!r} to {j.child!r}, but the file has no "
                        "such link")


def _joint(j, placement: np.ndarray, notes: list[str]) -> Joint:
    """The :class:`plant.chain.Joint` of actuated joint ``j`` at ``placement``: its limits and friction."""
    lim = _limits(j, notes)
    friction, damping = _dynamics(j)
    axis = j.axis if j.axis is not None else np.array([1.0, 0.0, 0.0])
    return Joint(j.name, "prismatic" if j.type == "prismatic" else "revolute",
                 rotation=placement[:3, :3], translation=placement[:3, 3], axis=tuple(axis),
                 friction=friction, damping=damping, **lim)


def _check_moves_mass(path: Path, joints: list[Joint], bodies: list[Body]) -> None:
    """Refuse a joint that moves no mass at all (every body from it to the tool massless): M would be singular."""
    beyond = 0.0
    for k in reversed(range(len(bodies))):
        b = bodies[k]
        beyond += b.mass + float(np.sum(np.abs(b.inertia)))
        if beyond == 0.0:
            raise UrdfError(
                f"{path}: joint {joints[k].name!r} moves no mass: the links beyond it "
                f"({bodies[k].name}) have no <inertial> or zero mass and inertia, so M(q) would be singular; "
                "give them their inertial data, or choose the tool link before that joint")


def from_urdf(path: str | Path, tool: str | None = None, lock: Mapping[str, float] | None = None,
              name: str | None = None, **values: object) -> SerialChain:
    """Read a URDF file into a :class:`plant.chain.SerialChain` (module docstring).

    Parameters
    ----------
    path
        The ``.urdf`` file (plain URDF; run xacro first for a ``.xacro``).
    tool
        The link whose frame is the tool frame (the payload's place); default the child link of
        the last actuated joint.
    lock
        ``{joint name: position}``: actuated (or mimic) joints held fixed at that position
        (rad or m) and merged like fixed joints.
    name
        Label of the chain; default the URDF's robot name.
    **values
        Further :class:`plant.chain.SerialChain` arguments (``g``, ``F_c``, ``F_v``, ``q0``,
        ``payload``, ...).

    Raises
    ------
    UrdfError
        The cases of the module docstring, naming the joint or link and what to do.
    ParameterError
        A non-physical inertia (the link is named) or a value out of range.

    Examples
    --------
    >>> import plant
    >>> chain = plant.from_urdf("ur5.urdf", tool="tool0")  # doctest: +SKIP
    """
    path = Path(path)
    robot = _load(path)
    lock = dict(lock or {})
    tree = _Tree.of(path, robot, lock)
    tool, chain_path, on_path = tree.serial_path(robot, tool)
    placements, tool_T = tree.placements(chain_path)
    notes: list[str] = []
    massless: list[str] = []
    out_joints, out_bodies = [], []
    for k, (j, Tj) in enumerate(zip(on_path, placements)):
        out_joints.append(_joint(j, Tj, notes))
        out_bodies.append(tree.body(j, k, notes, massless))
    if massless:
        notes.append(f"links without <inertial>, read as massless: {massless}")
    for locked, value in lock.items():
        notes.append(f"joint {locked!r} locked at {value:g}")
    _check_moves_mass(path, out_joints, out_bodies)
    return SerialChain(out_joints, out_bodies, tool=Frame(tool, tool_T[:3, :3], tool_T[:3, 3]),
                       name=name or robot.name or path.stem, source=str(path), notes=notes, **values)
