"""The manipulator as data: a serial chain of revolute links in a vertical plane.

Joint angles are measured from the downward vertical (``q = 0`` hangs down),
each relative to the previous link.  Link ``k`` has mass ``m[k]``, length
``l[k]``, its centre of mass at distance ``r_c[k]`` from its joint along the
link, and rotational inertia ``I_c[k]`` about its centre of mass.  The joints
carry Coulomb friction ``F_c[k]`` and viscous friction ``F_v[k]``; a disturbance
``tau_d[k] = d_amp[k] sin(d_omega t)`` acts on every joint.  A ``payload`` is a point mass at the
tip of the last link (0 by default).

Nothing here is specific to the paper's arm: :func:`plant.paper.paper_manipulator`
is one parameter set.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from plant.chain import Body, Frame, Joint, SerialChain
from plant.errors import ConfigurationError, ParameterError
from fmu_src.parameters import ParameterDef
from fmu_src.spec import Variable
from plant.parameters import Signal, check_value, per_joint

#: The parameter kinds a master may change during a run (FMU variability ``tunable``): the payload
#: and the disturbance.  Every other parameter is fixed once the FMU is initialised.
TUNABLE: frozenset[str] = frozenset({"payload", "d_amp", "d_omega"})


def _kind(symbol: str, per_joint: bool, unit: str, description: str, lower: float | None,
          strict: bool) -> ParameterDef:
    return ParameterDef(symbol, "joint" if per_joint else "scalar", unit=unit, description=description,
                        lower=lower, lower_strict=strict,
                        variability="tunable" if symbol in TUNABLE else "fixed")


#: The parameter vector ``p`` of the symbolic model and of the FMU, in order, as the project's one
#: parameter-definition type (:class:`fmu_src.parameters.ParameterDef`; the values come from the
#: arm's data, the description's ``{k}`` is the joint).
PARAMETER_KINDS: tuple[ParameterDef, ...] = (
    _kind("m", True, "kg", "mass of link {k}", 0.0, True),
    _kind("l", True, "m", "length of link {k} (joint {k} to joint {k1})", 0.0, True),
    _kind("r_c", True, "m", "distance from joint {k} to the centre of mass of link {k}, along the link", 0.0, False),
    _kind("I_c", True, "kg.m2", "rotational inertia of link {k} about its centre of mass (r_c = I_c = 0 makes M singular)", 0.0, False),
    _kind("g", False, "m/s2", "gravitational acceleration (acts along the downward vertical, q = 0)", 0.0, False),
    _kind("F_c", True, "N.m", "Coulomb friction amplitude of joint {k}: F = F_c sign(qd) + F_v qd", 0.0, False),
    _kind("F_v", True, "N.m.s/rad", "viscous friction coefficient of joint {k}", 0.0, False),
    _kind("d_amp", True, "N.m", "disturbance amplitude on joint {k}: tau_d = d_amp sin(d_omega t)", None, False),
    _kind("d_omega", False, "rad/s", "disturbance angular frequency", 0.0, False),
    _kind("q0", True, "rad", "initial angle of joint {k} (from the downward vertical, relative to link {km})", None, False),
    _kind("qd0", True, "rad/s", "initial angular velocity of joint {k}", None, False),
    _kind("payload", False, "kg", "payload: a point mass at the tip of the last link (tunable: a master may change "
          "it during a run)", 0.0, False),
)


def parameter_names(n: int) -> tuple[str, ...]:
    """The structured names of the parameter vector ``p`` for ``n`` links, in order."""
    names: list[str] = []
    for kind in PARAMETER_KINDS:
        names.extend(kind.fmu_names(n))
    return tuple(names)


def parameter_slices(n: int) -> dict[str, slice]:
    """Where each parameter kind sits in ``p``: ``{"m": slice(0, n), ..., "g": slice(4n, 4n+1), ...}``."""
    out: dict[str, slice] = {}
    i = 0
    for kind in PARAMETER_KINDS:
        size = kind.length(n, 1)
        out[kind.name] = slice(i, i + size)
        i += size
    return out


@dataclass(frozen=True)
class Link:
    """One rigid link.

    Parameters
    ----------
    m
        Mass (kg), > 0.
    l
        Length from its joint to the next joint (m), > 0.
    r_c
        Distance from its joint to its centre of mass along the link (m), >= 0.
    I_c
        Rotational inertia about its centre of mass (kg m^2), >= 0.

    The values are checked when a :class:`Manipulator` is built from the
    links, so that the error can name the link (``m[2]``).
    """

    m: float
    l: float
    r_c: float
    I_c: float

    @classmethod
    def point_mass_at_tip(cls, m: float, l: float) -> Link:
        """Mass lumped at the distal end: ``r_c = l``, ``I_c = 0`` (the paper's printed G)."""
        return cls(m=m, l=l, r_c=l, I_c=0.0)

    @classmethod
    def uniform_rod(cls, m: float, l: float) -> Link:
        """Uniform slender rod: ``r_c = l / 2``, ``I_c = m l^2 / 12``."""
        return cls(m=m, l=l, r_c=l / 2.0, I_c=m * l * l / 12.0)


@dataclass(frozen=True, init=False)
class Manipulator:
    """A planar serial manipulator with n revolute joints, as data.

    Parameters
    ----------
    links
        The links from the base outwards; ``n = len(links) >= 1``.
    g
        Gravitational acceleration (m/s^2), >= 0.
    F_c, F_v
        Coulomb amplitude (N m) and viscous coefficient (N m s/rad) per joint,
        >= 0; one number applies to every joint.
    d_amp, d_omega
        Disturbance ``tau_d = d_amp sin(d_omega t)`` per joint (N m; rad/s).
        ``d_amp = 0`` switches it off.
    payload
        A point mass at the tip of the last link (kg), >= 0.
    q0, qd0
        Initial state (rad, rad/s); one number applies to every joint.
    tau_max
        Actuator torque limit of each joint (N m), > 0, or ``None`` (default:
        no limits declared).  Data for controller design
        (:func:`controller.servo.servo_parameters`); the plant itself applies
        the torque it is given, so it is not a parameter of the plant FMU.
    name
        A label for tables and file names.

    Raises
    ------
    ConfigurationError
        ``links`` empty or not :class:`Link` objects, per-joint data of the wrong length.
    ParameterError
        A value non-finite or out of range (the message names the parameter and
        the range), or a link with ``r_c = 0`` and ``I_c = 0`` (its joint would
        have no inertia and ``M`` would be singular).
    """

    links: tuple[Link, ...]
    g: float
    F_c: tuple[float, ...]
    F_v: tuple[float, ...]
    d_amp: tuple[float, ...]
    d_omega: float
    q0: tuple[float, ...]
    qd0: tuple[float, ...]
    payload: float
    name: str
    tau_max: tuple[float, ...] | None

    def __init__(
        self,
        links: Sequence[Link],
        g: float = 9.81,
        F_c: float | Sequence[float] = 0.0,
        F_v: float | Sequence[float] = 0.0,
        d_amp: float | Sequence[float] = 0.0,
        d_omega: float = 1.0,
        q0: float | Sequence[float] = 0.0,
        qd0: float | Sequence[float] = 0.0,
        payload: float = 0.0,
        name: str = "manipulator",
        tau_max: float | Sequence[float] | None = None,
    ) -> None:
        try:
            links = tuple(links)
        except TypeError:
            raise ConfigurationError(f"links must be a sequence of plant.Link, not {links!r}") from None
        n = len(links)
        if n < 1:
            raise ConfigurationError("a manipulator needs n >= 1 links; 'links' is empty")
        for k, link in enumerate(links, start=1):
            if not isinstance(link, Link):
                raise ConfigurationError(f"links[{k}] is {link!r}, not a plant.Link")
        checked: dict[str, object] = {}
        raw = {
            "m": [lk.m for lk in links],
            "l": [lk.l for lk in links],
            "r_c": [lk.r_c for lk in links],
            "I_c": [lk.I_c for lk in links],
            "g": g,
            "F_c": F_c,
            "F_v": F_v,
            "d_amp": d_amp,
            "d_omega": d_omega,
            "q0": q0,
            "qd0": qd0,
            "payload": payload,
        }
        for kind in PARAMETER_KINDS:
            symbol = kind.name
            if kind.per_joint:
                values = per_joint(symbol, raw[symbol], n)
                checked[symbol] = tuple(kind.range.check(f"{symbol}[{k}]", v) for k, v in enumerate(values, start=1))
            else:
                if np.ndim(raw[symbol]) != 0:
                    raise ConfigurationError(f"parameter {symbol!r} must be one number, not {raw[symbol]!r}")
                checked[symbol] = kind.range.check(symbol, raw[symbol])
        for k in range(n):
            if checked["r_c"][k] == 0.0 and checked["I_c"][k] == 0.0:  # type: ignore[index]
                raise ParameterError(
                    f"link {k + 1} has r_c[{k + 1}] = 0 and I_c[{k + 1}] = 0: joint {k + 1} would have "
                    "no inertia and M(q) would be singular; give r_c > 0 or I_c > 0"
                )
        object.__setattr__(
            self,
            "links",
            tuple(
                Link(m=m, l=l, r_c=r, I_c=i)
                for m, l, r, i in zip(checked["m"], checked["l"], checked["r_c"], checked["I_c"])  # type: ignore[call-overload]
            ),
        )
        for symbol in ("g", "F_c", "F_v", "d_amp", "d_omega", "q0", "qd0", "payload"):
            object.__setattr__(self, symbol, checked[symbol])
        object.__setattr__(self, "name", str(name))
        if tau_max is not None:
            tau_max = tuple(check_value(f"tau_max[{k}]", v, 0.0, None, True)
                            for k, v in enumerate(per_joint("tau_max", tau_max, n), start=1))
        object.__setattr__(self, "tau_max", tau_max)

    @classmethod
    def from_parameters(cls, values: Mapping[str, float], name: str = "manipulator",
                        strict: bool = True) -> Manipulator:
        """The arm whose FMU parameter values are ``values`` (the inverse of :meth:`parameters`).

        Parameters
        ----------
        values
            ``{"m[1]": 4.5, ..., "g": 10.0, ...}``: every name of :func:`parameter_names` for
            some ``n`` (read off the ``m[k]`` entries), as a plant FMU's parameters are.
        name
            Label of the arm.
        strict
            Refuse names that are not the arm's (default); ``False`` ignores them, for example the
            FMU runtime's own ``max_internal_step`` among all the parameters an FMU reports.

        Raises
        ------
        ConfigurationError
            A name of :func:`parameter_names` is missing, or (``strict``) a name is not one of them.
        ParameterError
            A value is out of range (as for the constructor).
        """
        n = 0
        while f"m[{n + 1}]" in values:
            n += 1
        if n == 0:
            raise ConfigurationError("the parameter values have no link masses m[1], m[2], ...")
        expected = parameter_names(n)
        missing = [k for k in expected if k not in values]
        extra = sorted(set(values) - set(expected)) if strict else []
        if missing or extra:
            raise ConfigurationError(
                f"parameter values of a {n}-link arm: missing {missing}, unknown {extra}; "
                "give exactly the names of plant.arm.parameter_names(n)"
            )
        def joint(symbol: str) -> list[float]:
            return [values[f"{symbol}[{k}]"] for k in range(1, n + 1)]

        links = [Link(m=m, l=l, r_c=r, I_c=i) for m, l, r, i in
                 zip(joint("m"), joint("l"), joint("r_c"), joint("I_c"))]
        kwargs = {k.name: (joint(k.name) if k.per_joint else values[k.name])
                  for k in PARAMETER_KINDS if k.name not in ("m", "l", "r_c", "I_c")}
        return cls(links, name=name, **kwargs)

    @property
    def n(self) -> int:
        """Number of links (joints)."""
        return len(self.links)

    def parameter_vector(self) -> np.ndarray:
        """The values of ``p`` in the order of :func:`parameter_names`."""
        values: list[float] = []
        for kind in PARAMETER_KINDS:
            if kind.name in ("m", "l", "r_c", "I_c"):
                values.extend(getattr(lk, kind.name) for lk in self.links)
            elif kind.per_joint:
                values.extend(getattr(self, kind.name))
            else:
                values.append(getattr(self, kind.name))
        return np.array(values, dtype=float)

    def parameters(self) -> tuple[Variable, ...]:
        """Every parameter as the FMU variable it becomes (name, value as ``start``, unit,
        description, range, variability), from :data:`plant.arm.PARAMETER_KINDS` and this arm's values."""
        out: list[Variable] = []
        values = iter(self.parameter_vector())
        n = self.n
        for kind in PARAMETER_KINDS:
            joints = range(1, n + 1) if kind.per_joint else [0]
            for k, name in zip(joints, kind.fmu_names(n)):
                text = kind.description.format(k=k, k1=k + 1, km=("the vertical" if k == 1 else f"link {k - 1}"))
                if kind.name == "l" and k == n:
                    text = f"length of link {k} (joint {k} to the tip)"
                out.append(Variable(name, start=float(next(values)), unit=kind.unit, description=text,
                                    lower=kind.lower, upper=kind.upper, lower_strict=kind.lower_strict,
                                    variability=kind.variability))
        return tuple(out)

    def signals(self) -> tuple[Signal, ...]:
        """The declaration of the states ``q, qd`` (outputs, with start values ``q0, qd0``) and the input ``tau``."""
        n = self.n
        out = [
            Signal(f"q[{k}]", "output", "rad",
                   f"angle of joint {k} ({'from the downward vertical' if k == 1 else f'relative to link {k - 1}'})",
                   self.q0[k - 1], True, f"q0[{k}]")
            for k in range(1, n + 1)
        ]
        out += [Signal(f"qd[{k}]", "output", "rad/s", f"angular velocity of joint {k}", self.qd0[k - 1], True,
                       f"qd0[{k}]") for k in range(1, n + 1)]
        out += [Signal(f"tau[{k}]", "input", "N.m", f"torque applied at joint {k}", 0.0) for k in range(1, n + 1)]
        return tuple(out)

    def chain(self) -> SerialChain:
        """This planar arm as a spatial :class:`plant.chain.SerialChain`: the same arm, one case of
        the general description.

        The plane is ``x`` (horizontal) and ``y`` (up); every joint turns about ``z``; at ``q = 0``
        link ``k`` points down (``-y``), so joint ``k + 1`` sits at ``(0, -l_k, 0)`` in frame ``k``,
        the centre of mass at ``(0, -r_c, 0)``, the payload's tool frame at ``(0, -l_n, 0)`` in frame
        ``n``, and gravity acts along ``-y``.  A planar link has only its in-plane inertia ``I_c``;
        the chain's bodies get the inertia of a thin body along the link, ``I_xx = I_zz = I_c``,
        ``I_yy = 0``, which satisfies the triangle inequalities and leaves the planar dynamics
        unchanged (only ``I_zz`` enters it).  The torque limits become the joints' effort limits;
        the joints have no position or velocity limits.

        :func:`plant.spatial.derive_spatial` of the chain gives the ``M``, ``C``, ``G`` of
        :func:`plant.derive_model` of this arm to round-off (the tests check 1e-12).
        """
        effort = self.tau_max if self.tau_max is not None else (float("inf"),) * self.n
        joints = []
        for k in range(self.n):
            previous = self.links[k - 1].l if k > 0 else 0.0
            joints.append(Joint(f"joint_{k + 1}", "revolute", translation=(0.0, -previous, 0.0), axis=(0.0, 0.0, 1.0),
                                effort=effort[k]))
        bodies = [Body(f"link_{k + 1}", lk.m, (0.0, -lk.r_c, 0.0), (lk.I_c, 0.0, 0.0, 0.0, 0.0, lk.I_c))
                  for k, lk in enumerate(self.links)]
        return SerialChain(joints, bodies, tool=Frame("tip", translation=(0.0, -self.links[-1].l, 0.0)),
                           gravity_direction=(0.0, -1.0, 0.0), g=self.g, F_c=self.F_c, F_v=self.F_v,
                           d_amp=self.d_amp, d_omega=self.d_omega, q0=self.q0, qd0=self.qd0,
                           payload=self.payload, name=self.name, source="planar")

    def with_values(self, **changes: object) -> Manipulator:
        """A copy with some of the constructor's arguments changed (validated again)."""
        base = dict(
            links=self.links, g=self.g, F_c=self.F_c, F_v=self.F_v, d_amp=self.d_amp,
            d_omega=self.d_omega, q0=self.q0, qd0=self.qd0, payload=self.payload, name=self.name,
            tau_max=self.tau_max,
        )
        unknown = set(changes) - set(base)
        if unknown:
            raise ConfigurationError(f"unknown Manipulator argument(s) {sorted(unknown)}; known: {sorted(base)}")
        base.update(changes)
        return Manipulator(**base)  # type: ignore[arg-type]

