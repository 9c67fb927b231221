"""The manipulator as data, in space: a serial chain of revolute and prismatic joints.

This is the one description every arm of the package reduces to.  A URDF file
(:func:`plant.urdf.from_urdf`), a named robot (:func:`plant.robots.robot`) and a planar
:class:`plant.Manipulator` (:meth:`plant.Manipulator.chain`) all give a :class:`SerialChain`, and
:func:`plant.spatial.derive_spatial` derives eq. (1) of the paper for any of them.

Frames
------
Frame 0 is the base.  Joint ``k`` (``k = 1..n``) sits at the origin of frame ``k``, placed in
frame ``k - 1`` by a fixed rotation ``R_k`` and translation ``p_k`` (the URDF joint ``origin``),
and moves frame ``k`` about (revolute) or along (prismatic) the unit ``axis_k`` of frame ``k``:

.. math::

    {}^{k-1}T_k(q_k) = \\begin{pmatrix} R_k E_k(q_k) & p_k + R_k\\, \\mathrm{axis}_k\\, d_k \\\\
                                      0 & 1 \\end{pmatrix}, \\qquad
    E_k = \\mathrm{Rot}(\\mathrm{axis}_k, q_k),\\; d_k = 0 \\text{ (revolute)}, \\qquad
    E_k = 1,\\; d_k = q_k \\text{ (prismatic)}.

Body ``k`` is rigidly attached to frame ``k`` (everything a fixed joint attaches beyond joint
``k`` is merged into it).  Its inertial data, in frame ``k``: the mass ``m_k``, the centre of mass
``c_k`` and the inertia tensor ``I_k`` about the centre of mass (axes of frame ``k``).  The tool
frame, where a payload (a point mass, FMU parameter ``payload``) sits, is a fixed placement in
frame ``n``.  Gravity has magnitude ``g`` (FMU parameter) and a fixed direction in frame 0 (the
URDF convention: ``-z``).

Friction acts at every joint, ``F(qd) = F_c sign(qd) + F_v qd`` (URDF ``dynamics``: ``friction``
is ``F_c``, ``damping`` is ``F_v``); the disturbance is ``tau_d = d_amp sin(d_omega t)``, as for
the planar arm.

Parameters and constants
------------------------
The FMU parameters (:meth:`SerialChain.parameters`) are per link ``m[k]``, ``c_x[k], c_y[k],
c_z[k]``, ``I_xx[k], I_xy[k], I_xz[k], I_yy[k], I_yz[k], I_zz[k]`` and, as for the planar arm,
``g``, ``F_c[k]``, ``F_v[k]``, ``d_amp[k]``, ``d_omega``, ``q0[k]``, ``qd0[k]``, ``payload``.  The
kinematics (joint placements, axes, the tool frame, the direction of gravity) are constants of
the chain, folded into the generated code; change them by editing the URDF.  The joint limits
(position, velocity, effort) are plant data: the effort limits are the actuator limits
``tau_max`` that controller design uses; the plant applies whatever torque it receives.

Physical inertia
----------------
Every body is checked when a chain is built: ``m >= 0``, ``I`` symmetric with principal moments
``I_1, I_2, I_3 >= 0`` satisfying the triangle inequalities ``I_a + I_b >= I_c`` (the density
``rho >= 0`` of a real body gives ``I_a + I_b - I_c = 2 int rho x_c^2 >= 0``).  The tolerance is
``1e-9 (I_1 + I_2 + I_3)``: a URDF prints its inertias to 6-12 digits, so a thin rod or disc
whose exact moments meet the inequality with equality may miss it by the rounding of the last
digit printed, 1e-12 relative or less, while any real error in the data is far larger.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from fmu_src.parameters import ParameterDef
from fmu_src.spec import Variable
from plant.errors import ConfigurationError, ParameterError
from plant.parameters import Signal, check_value, per_joint

#: Relative tolerance of the physical-inertia check (module docstring).
INERTIA_TOLERANCE = 1e-9

JOINT_KINDS = ("revolute", "prismatic")

#: The parameter kinds a master may change during a run (as for the planar arm).
TUNABLE: frozenset[str] = frozenset({"payload", "d_amp", "d_omega"})

#: Inertia tensor entries, in the order of a body's ``inertia`` tuple.
INERTIA_ENTRIES = ("I_xx", "I_xy", "I_xz", "I_yy", "I_yz", "I_zz")
COM_ENTRIES = ("c_x", "c_y", "c_z")


def _kind(symbol: str, per_joint: bool, unit: str, description: str, lower: float | None) -> ParameterDef:
    return ParameterDef(symbol, "joint" if per_joint else "scalar", unit=unit, description=description,
                        lower=lower, variability="tunable" if symbol in TUNABLE else "fixed")


#: The parameter vector ``p`` of the spatial model and its FMU, in order.  ``{k}`` is the joint
#: (the body it moves), ``{link}`` the body's name; the units of the joint quantities are those of
#: a revolute joint and become m, N, ... for a prismatic one (:meth:`SerialChain.parameters`).
PARAMETER_KINDS: tuple[ParameterDef, ...] = (
    _kind("m", True, "kg", "mass of body {k} ({link}), moved by joint {k}", 0.0),
    _kind("c_x", True, "m", "centre of mass of body {k} ({link}): x in frame {k}", None),
    _kind("c_y", True, "m", "centre of mass of body {k} ({link}): y in frame {k}", None),
    _kind("c_z", True, "m", "centre of mass of body {k} ({link}): z in frame {k}", None),
    _kind("I_xx", True, "kg.m2", "inertia of body {k} ({link}) about its centre of mass, xx (axes of frame {k})", 0.0),
    _kind("I_xy", True, "kg.m2", "inertia of body {k} ({link}) about its centre of mass, xy (axes of frame {k})", None),
    _kind("I_xz", True, "kg.m2", "inertia of body {k} ({link}) about its centre of mass, xz (axes of frame {k})", None),
    _kind("I_yy", True, "kg.m2", "inertia of body {k} ({link}) about its centre of mass, yy (axes of frame {k})", 0.0),
    _kind("I_yz", True, "kg.m2", "inertia of body {k} ({link}) about its centre of mass, yz (axes of frame {k})", None),
    _kind("I_zz", True, "kg.m2", "inertia of body {k} ({link}) about its centre of mass, zz (axes of frame {k})", 0.0),
    _kind("g", False, "m/s2", "gravitational acceleration (along {gravity} of the base frame)", 0.0),
    _kind("F_c", True, "N.m", "Coulomb friction amplitude of joint {k} ({joint}): F = F_c sign(qd) + F_v qd", 0.0),
    _kind("F_v", True, "N.m.s/rad", "viscous friction coefficient of joint {k} ({joint})", 0.0),
    _kind("d_amp", True, "N.m", "disturbance amplitude on joint {k}: tau_d = d_amp sin(d_omega t)", None),
    _kind("d_omega", False, "rad/s", "disturbance angular frequency", 0.0),
    _kind("q0", True, "rad", "initial position of joint {k} ({joint})", None),
    _kind("qd0", True, "rad/s", "initial velocity of joint {k} ({joint})", None),
    _kind("payload", False, "kg", "payload: a point mass at the tool frame ({tool}) (tunable: a master may change "
          "it during a run)", 0.0),
)

#: Units of the joint quantities, by joint kind: position, velocity, force, viscous coefficient.
JOINT_UNITS = {
    "revolute": {"q": "rad", "qd": "rad/s", "qdd": "rad/s2", "tau": "N.m", "F_v": "N.m.s/rad"},
    "prismatic": {"q": "m", "qd": "m/s", "qdd": "m/s2", "tau": "N", "F_v": "N.s/m"},
}
_UNIT_OF_KIND = {"q0": "q", "qd0": "qd", "F_c": "tau", "d_amp": "tau", "F_v": "F_v"}


def parameter_names(n: int) -> tuple[str, ...]:
    """The structured names of the spatial parameter vector ``p`` for ``n`` joints, in order."""
    return tuple(name for kind in PARAMETER_KINDS for name in kind.fmu_names(n))


def parameter_slices(n: int) -> dict[str, slice]:
    """Where each parameter kind sits in ``p`` (``{"m": slice(0, n), ...}``)."""
    out: dict[str, slice] = {}
    i = 0
    for kind in PARAMETER_KINDS:
        size = kind.length(n, 1)
        out[kind.name] = slice(i, i + size)
        i += size
    return out


def _vector(name: str, value: object, size: int) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} = {value!r} must be {size} numbers") from None
    if arr.size != size or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{name} = {value!r} must be {size} finite numbers")
    return tuple(float(x) for x in arr)


def _rotation(name: str, value: object) -> tuple[tuple[float, ...], ...]:
    flat = _vector(name, value, 9)
    R = np.array(flat).reshape(3, 3)
    if np.max(np.abs(R @ R.T - np.eye(3))) > 1e-9 or np.linalg.det(R) < 0:
        raise ConfigurationError(f"{name} is not a rotation matrix (R R^T != 1 or det R < 0): {R.tolist()}")
    return tuple(tuple(row) for row in R)


@dataclass(frozen=True)
class Frame:
    """A fixed placement: ``rotation`` (3 x 3, rows) and ``translation`` (m) in the parent frame."""

    name: str = "tool"
    rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotation", _rotation(f"frame {self.name!r} rotation", self.rotation))
        object.__setattr__(self, "translation", _vector(f"frame {self.name!r} translation", self.translation, 3))

    @property
    def matrix(self) -> np.ndarray:
        """The 4 x 4 homogeneous transform."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.translation
        return T


@dataclass(frozen=True)
class Joint:
    """One actuated joint of the chain (module docstring: frames).

    Parameters
    ----------
    name
        The joint's name (the URDF's).
    kind
        ``"revolute"`` or ``"prismatic"``.
    rotation, translation
        ``R_k`` and ``p_k``: frame ``k`` at ``q_k = 0`` placed in frame ``k - 1``.
    axis
        Unit axis in frame ``k`` (normalised here).
    lower, upper
        Position limits (rad or m); ``-inf, inf`` for an unlimited (URDF ``continuous``) joint.
    velocity, effort
        Velocity limit (rad/s or m/s) and effort limit (N.m or N), ``> 0``; ``inf`` when not given.
    friction, damping
        Defaults of ``F_c`` and ``F_v`` (the URDF ``dynamics`` element), ``>= 0``.
    """

    name: str
    kind: str = "revolute"
    rotation: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf
    friction: float = 0.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in JOINT_KINDS:
            raise ConfigurationError(f"joint {self.name!r}: kind {self.kind!r} is not one of {JOINT_KINDS}")
        object.__setattr__(self, "rotation", _rotation(f"joint {self.name!r} origin rotation", self.rotation))
        object.__setattr__(self, "translation", _vector(f"joint {self.name!r} origin", self.translation, 3))
        axis = np.array(_vector(f"joint {self.name!r} axis", self.axis, 3))
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            raise ConfigurationError(f"joint {self.name!r} has a zero axis; give its direction, e.g. (0, 0, 1)")
        # an axis given as a unit vector stays bit for bit (a division by 1.0 would not change it either)
        object.__setattr__(self, "axis", tuple(float(a) for a in (axis if norm == 1.0 else axis / norm)))
        lo, hi = float(self.lower), float(self.upper)
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise ConfigurationError(f"joint {self.name!r}: position limits lower = {self.lower!r}, upper = "
                                     f"{self.upper!r} need lower < upper")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        for attr in ("velocity", "effort"):
            value = float(getattr(self, attr))
            if not value > 0:
                raise ConfigurationError(f"joint {self.name!r}: {attr} limit {value!r} must be > 0 (or inf: none)")
            object.__setattr__(self, attr, value)
        for attr in ("friction", "damping"):
            object.__setattr__(self, attr, check_value(f"joint {self.name!r} {attr}", getattr(self, attr), 0.0))

    @property
    def units(self) -> dict[str, str]:
        """Units of ``q, qd, qdd, tau, F_v`` for this joint's kind."""
        return JOINT_UNITS[self.kind]


@dataclass(frozen=True)
class Body:
    """The inertial data of one rigid body, in its own frame (module docstring).

    Parameters
    ----------
    name
        The body's name (the URDF link's, with ``+`` and the names of the links merged into it).
    mass
        kg, ``>= 0``.
    com
        Centre of mass ``c`` (m) in the body's frame.
    inertia
        ``(I_xx, I_xy, I_xz, I_yy, I_yz, I_zz)`` (kg m^2) about the centre of mass, axes of the
        body's frame.

    Raises
    ------
    ParameterError
        A negative or non-finite mass, or an inertia that no real body has (not positive
        semi-definite, or a triangle inequality violated; module docstring), with the body's name
        and what to do.
    """

    name: str
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        try:
            m = math.nan if isinstance(self.mass, bool) else float(self.mass)
        except (TypeError, ValueError):
            m = math.nan
        if not math.isfinite(m) or m < 0:
            raise ParameterError(
                f"body {self.name!r} has mass {self.mass!r}: a mass must be a finite number >= 0 kg; "
                "correct the <mass> of its <inertial> element")
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "com", _vector(f"body {self.name!r} centre of mass", self.com, 3))
        inertia = _vector(f"body {self.name!r} inertia", self.inertia, 6)
        object.__setattr__(self, "inertia", inertia)
        check_inertia(self.name, self.inertia_matrix)

    @property
    def inertia_matrix(self) -> np.ndarray:
        """The 3 x 3 inertia tensor about the centre of mass."""
        xx, xy, xz, yy, yz, zz = self.inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    @classmethod
    def from_matrix(cls, name: str, mass: float, com: Sequence[float], inertia: np.ndarray) -> Body:
        """A body from a 3 x 3 inertia tensor about the centre of mass (symmetrised)."""
        I = 0.5 * (np.asarray(inertia, float) + np.asarray(inertia, float).T)
        return cls(name, mass, tuple(com), (I[0, 0], I[0, 1], I[0, 2], I[1, 1], I[1, 2], I[2, 2]))

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> Body:
        """The same body described in a frame where its own frame sits at ``(rotation, translation)``."""
        R = np.asarray(rotation, float)
        return Body.from_matrix(self.name, self.mass, R @ np.array(self.com) + np.asarray(translation, float),
                                R @ self.inertia_matrix @ R.T)


def check_inertia(name: str, inertia: np.ndarray) -> None:
    """Refuse an inertia tensor no real body has (module docstring), naming the body ``name``."""
    I = np.asarray(inertia, float)
    if not np.all(np.isfinite(I)):
        raise ParameterError(f"body {name!r}: its inertia has non-finite entries {I.tolist()}")
    principal = np.linalg.eigvalsh(I)
    scale = float(np.sum(np.abs(principal)))
    tol = INERTIA_TOLERANCE * scale
    if principal[0] < -tol:
        raise ParameterError(
            f"body {name!r}: its inertia tensor is not positive semi-definite (principal moments "
            f"{principal.tolist()} kg.m2); no real body has a negative moment of inertia: correct the "
            "<inertia> of its <inertial> element")
    a, b, c = principal
    if a + b < c - tol:
        raise ParameterError(
            f"body {name!r}: its principal moments of inertia {principal.tolist()} kg.m2 violate the "
            f"triangle inequality I_1 + I_2 >= I_3 ({a + b:.6g} < {c:.6g}); no real body has them: correct "
            "the <inertia> of its <inertial> element")


def merge_bodies(name: str, bodies: Sequence[Body]) -> Body:
    """One body with the total mass, centre of mass and inertia of ``bodies`` (all in one frame).

    .. math::

        m = \\sum m_i, \\quad c = \\frac{1}{m} \\sum m_i c_i, \\quad
        I = \\sum I_i + m_i (\\lVert d_i \\rVert^2 1 - d_i d_i^T), \\; d_i = c_i - c

    (``c = 0`` when ``m = 0``).
    """
    m = sum(b.mass for b in bodies)
    if m > 0:
        c = sum(b.mass * np.array(b.com) for b in bodies) / m
    else:
        c = np.zeros(3)
    I = np.zeros((3, 3))
    for b in bodies:
        d = np.array(b.com) - c
        I += b.inertia_matrix + b.mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return Body.from_matrix(name, m, c, I)


@dataclass(frozen=True, init=False)
class SerialChain:
    """A serial manipulator with ``n`` revolute or prismatic joints, as data (module docstring).

    Parameters
    ----------
    joints
        The ``n >= 1`` joints from the base outwards (:class:`Joint`).
    bodies
        ``n`` bodies; body ``k`` moves with joint ``k`` (:class:`Body`).
    tool
        The tool frame in frame ``n`` (:class:`Frame`), where the payload sits.
    gravity_direction
        Unit vector of gravity in the base frame (default ``(0, 0, -1)``, the URDF convention).
    g
        Magnitude of gravity (m/s^2), ``>= 0``.
    F_c, F_v
        Coulomb amplitude and viscous coefficient per joint, ``>= 0``; default: the joints'
        ``friction`` and ``damping``.
    d_amp, d_omega
        Disturbance ``tau_d = d_amp sin(d_omega t)`` (default off).
    q0, qd0
        Initial state; default ``q0``: 0 where that is within the joint's limits, else the middle
        of its range.
    payload
        Point mass at the tool frame (kg), ``>= 0``.
    name
        A label for tables, file names and FMU descriptions.
    source
        Where the chain came from (a URDF path, ``"planar"``), for messages and descriptions.
    notes
        Readings taken while building the chain (merged links, locked joints, massless links),
        kept for the record.

    Raises
    ------
    ConfigurationError
        Data of the wrong shape or type.
    ParameterError
        A value out of range, or a non-physical body.
    """

    joints: tuple[Joint, ...]
    bodies: tuple[Body, ...]
    tool: Frame
    gravity_direction: tuple[float, float, float]
    g: float
    F_c: tuple[float, ...]
    F_v: tuple[float, ...]
    d_amp: tuple[float, ...]
    d_omega: float
    q0: tuple[float, ...]
    qd0: tuple[float, ...]
    payload: float
    name: str
    source: str
    notes: tuple[str, ...] = field(default=())

    def __init__(
        self,
        joints: Sequence[Joint],
        bodies: Sequence[Body],
        tool: Frame | None = None,
        gravity_direction: Sequence[float] = (0.0, 0.0, -1.0),
        g: float = 9.81,
        F_c: float | Sequence[float] | None = None,
        F_v: float | Sequence[float] | None = None,
        d_amp: float | Sequence[float] = 0.0,
        d_omega: float = 1.0,
        q0: float | Sequence[float] | None = None,
        qd0: float | Sequence[float] = 0.0,
        payload: float = 0.0,
        name: str = "chain",
        source: str = "",
        notes: Sequence[str] = (),
    ) -> None:
        joints, bodies = tuple(joints), tuple(bodies)
        n = len(joints)
        if n < 1:
            raise ConfigurationError("a serial chain needs n >= 1 joints; 'joints' is empty")
        if not all(isinstance(j, Joint) for j in joints):
            raise ConfigurationError("joints must be plant.chain.Joint objects")
        if len(bodies) != n or not all(isinstance(b, Body) for b in bodies):
            raise ConfigurationError(f"a chain of {n} joints needs {n} plant.chain.Body objects, one per joint")
        names = [j.name for j in joints]
        if len(set(names)) != n:
            raise ConfigurationError(f"joint names must be distinct: {names}")
        tool = Frame() if tool is None else tool
        if not isinstance(tool, Frame):
            raise ConfigurationError(f"tool must be a plant.chain.Frame, not {tool!r}")
        direction = np.array(_vector("gravity_direction", gravity_direction, 3))
        if abs(float(np.linalg.norm(direction)) - 1.0) > 1e-12:
            raise ConfigurationError(f"gravity_direction {tuple(direction)} must be a unit vector")
        if q0 is None:
            q0 = tuple(0.0 if j.lower <= 0.0 <= j.upper else 0.5 * (j.lower + j.upper) for j in joints)
        F_c = tuple(j.friction for j in joints) if F_c is None else F_c
        F_v = tuple(j.damping for j in joints) if F_v is None else F_v
        values = {"g": g, "F_c": F_c, "F_v": F_v, "d_amp": d_amp, "d_omega": d_omega, "q0": q0, "qd0": qd0,
                  "payload": payload}
        kinds = {k.name: k for k in PARAMETER_KINDS}
        for symbol, raw in values.items():
            kind = kinds[symbol]
            if kind.per_joint:
                object.__setattr__(self, symbol, tuple(
                    kind.range.check(f"{symbol}[{k}]", v) for k, v in enumerate(per_joint(symbol, raw, n, "chain"), start=1)))
            else:
                if np.ndim(raw) != 0:
                    raise ConfigurationError(f"parameter {symbol!r} must be one number, not {raw!r}")
                object.__setattr__(self, symbol, kind.range.check(symbol, raw))
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "bodies", bodies)
        object.__setattr__(self, "tool", tool)
        object.__setattr__(self, "gravity_direction", tuple(float(x) for x in direction))
        object.__setattr__(self, "name", str(name))
        object.__setattr__(self, "source", str(source))
        object.__setattr__(self, "notes", tuple(notes))

    # ------------------------------------------------------------------ shape and limits
    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` position limits per joint (``-inf, inf`` where there are none)."""
        return (np.array([j.lower for j in self.joints]), np.array([j.upper for j in self.joints]))

    @property
    def velocity_limits(self) -> np.ndarray:
        """Velocity limit per joint (``inf`` where none is given)."""
        return np.array([j.velocity for j in self.joints])

    @property
    def effort_limits(self) -> np.ndarray:
        """Effort (actuator) limit per joint, N.m or N (``inf`` where none is given)."""
        return np.array([j.effort for j in self.joints])

    @property
    def tau_max(self) -> tuple[float, ...] | None:
        """The actuator limits for controller design: the effort limits, or ``None`` if any joint has none."""
        eff = self.effort_limits
        return tuple(float(e) for e in eff) if np.all(np.isfinite(eff)) else None

    def sample_positions(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` positions uniform within the joint limits (``[-pi, pi]`` for an unlimited joint),
        shape ``(count, n)``."""
        lo, hi = self.position_limits
        lo = np.where(np.isfinite(lo), lo, -np.pi)
        hi = np.where(np.isfinite(hi), hi, np.pi)
        return lo + (hi - lo) * rng.uniform(size=(count, self.n))

    # ------------------------------------------------------------------ parameters
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The FMU names of ``p``, in order (:func:`parameter_names`)."""
        return parameter_names(self.n)

    def parameter_vector(self) -> np.ndarray:
        """The values of ``p`` in the order of :func:`parameter_names`."""
        out: list[float] = []
        out += [b.mass for b in self.bodies]
        for i in range(3):
            out += [b.com[i] for b in self.bodies]
        for i in range(6):
            out += [b.inertia[i] for b in self.bodies]
        for symbol in ("g", "F_c", "F_v", "d_amp", "d_omega", "q0", "qd0", "payload"):
            v = getattr(self, symbol)
            out += list(v) if isinstance(v, tuple) else [v]
        return np.array(out, dtype=float)

    def parameters(self) -> tuple[Variable, ...]:
        """Every parameter as the FMU variable it becomes (name, value, unit, description, range)."""
        values = iter(self.parameter_vector())
        gravity = "(" + ", ".join(f"{x:g}" for x in self.gravity_direction) + ")"
        out: list[Variable] = []
        for kind in PARAMETER_KINDS:
            joints = range(1, self.n + 1) if kind.per_joint else [0]
            for k, name in zip(joints, kind.fmu_names(self.n)):
                joint = self.joints[k - 1] if k else None
                text = kind.description.format(
                    k=k, link=self.bodies[k - 1].name if k else "", joint=joint.name if joint else "",
                    gravity=gravity, tool=self.tool.name)
                unit = kind.unit
                if joint is not None and kind.name in _UNIT_OF_KIND:
                    unit = joint.units[_UNIT_OF_KIND[kind.name]]
                out.append(Variable(name, start=float(next(values)), unit=unit, description=text,
                                    lower=kind.lower, upper=kind.upper, lower_strict=kind.lower_strict,
                                    variability=kind.variability))
        return tuple(out)

    def signals(self) -> tuple[Signal, ...]:
        """The states ``q, qd`` (outputs, start values ``q0, qd0``) and the input ``tau``."""
        n = self.n
        out = [Signal(f"q[{k}]", "output", j.units["q"], f"position of joint {k} ({j.name})",
                      self.q0[k - 1], True, f"q0[{k}]") for k, j in enumerate(self.joints, start=1)]
        out += [Signal(f"qd[{k}]", "output", j.units["qd"], f"velocity of joint {k} ({j.name})",
                       self.qd0[k - 1], True, f"qd0[{k}]") for k, j in enumerate(self.joints, start=1)]
        out += [Signal(f"tau[{k}]", "input", j.units["tau"], f"torque (force) applied at joint {k} ({j.name})", 0.0)
                for k, j in enumerate(self.joints, start=1)]
        assert len(out) == 3 * n
        return tuple(out)

    def with_values(self, **changes: object) -> SerialChain:
        """A copy with some constructor arguments changed (validated again)."""
        base = dict(joints=self.joints, bodies=self.bodies, tool=self.tool,
                    gravity_direction=self.gravity_direction, g=self.g, F_c=self.F_c, F_v=self.F_v,
                    d_amp=self.d_amp, d_omega=self.d_omega, q0=self.q0, qd0=self.qd0, payload=self.payload,
                    name=self.name, source=self.source, notes=self.notes)
        unknown = set(changes) - set(base)
        if unknown:
            raise ConfigurationError(f"unknown SerialChain argument(s) {sorted(unknown)}; known: {sorted(base)}")
        base.update(changes)
        return SerialChain(**base)  # type: ignore[arg-type]

    def with_parameters(self, values: Mapping[str, float], strict: bool = True) -> SerialChain:
        """The same kinematics with the FMU parameter values ``values`` (the inverse of :meth:`parameters`).

        Parameters
        ----------
        values
            ``{"m[1]": 3.7, ..., "payload": 0.5}``: every name of :attr:`parameter_names`, as a plant
            FMU reports them.
        strict
            Refuse names that are not the chain's (default); ``False`` ignores them (the FMU
            runtime's own ``max_internal_step``, for example).

        Raises
        ------
        ConfigurationError
            A name is missing, or (``strict``) unknown.
        ParameterError
            A value out of range, or a body made non-physical by the values.
        """
        n = self.n
        expected = self.parameter_names
        missing = [k for k in expected if k not in values]
        extra = sorted(set(values) - set(expected)) if strict else []
        if missing or extra:
            raise ConfigurationError(f"parameter values of {self.name!r}: missing {missing}, unknown {extra}; "
                                     "give exactly the names of its parameter_names")

        def joint(symbol: str) -> list[float]:
            return [float(values[f"{symbol}[{k}]"]) for k in range(1, n + 1)]

        for k in range(1, n + 1):
            for symbol in ("m", *COM_ENTRIES, *INERTIA_ENTRIES):
                check_value(f"{symbol}[{k}]", values[f"{symbol}[{k}]"],
                            next(d.lower for d in PARAMETER_KINDS if d.name == symbol))
        com = list(zip(*(joint(s) for s in COM_ENTRIES)))
        inertia = list(zip(*(joint(s) for s in INERTIA_ENTRIES)))
        bodies = tuple(Body(b.name, m, c, i) for b, m, c, i in zip(self.bodies, joint("m"), com, inertia))
        return self.with_values(bodies=bodies, g=values["g"], F_c=joint("F_c"), F_v=joint("F_v"),
                                d_amp=joint("d_amp"), d_omega=values["d_omega"], q0=joint("q0"),
                                qd0=joint("qd0"), payload=values["payload"])

    def describe(self) -> str:
        """A short table of the joints, limits and bodies, for people."""
        lines = [f"{self.name}: {self.n} joints" + (f" (from {self.source})" if self.source else ""),
                 f"{'k':>2} {'joint':<24} {'kind':<9} {'lower':>8} {'upper':>8} {'vel':>6} {'effort':>7}  "
                 f"{'body':<28} {'mass':>7}"]
        for k, (j, b) in enumerate(zip(self.joints, self.bodies), start=1):
            lines.append(f"{k:>2} {j.name:<24} {j.kind:<9} {j.lower:>8.4g} {j.upper:>8.4g} {j.velocity:>6.4g} "
                         f"{j.effort:>7.4g}  {b.name[:28]:<28} {b.mass:>7.4g}")
        lines.append(f"tool frame {self.tool.name!r} at {tuple(round(x, 6) for x in self.tool.translation)} in frame "
                     f"{self.n}; gravity {self.g:g} m/s2 along {self.gravity_direction}")
        lines += [f"note: {note}" for note in self.notes]
        return "\n".join(lines)
