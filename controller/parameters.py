"""The controllers' parameter tables: one source of truth for names, defaults, units and ranges.

Each controller has an ordered table of :class:`fmu_src.parameters.ParameterDef` (the project's one
parameter-definition type).  The same table gives

* the order of the parameter vector ``p`` that the symbolic functions take
  (:func:`split`),
* the FMU parameter variables (names such as ``L1[2]``, units, start values and
  the lower bounds the runtime enforces), built in :mod:`controller.fmu_spec`,
* the validated value sets the master and the tests use
  (:class:`ParameterSet`, :func:`parameter_values`).

Numbers the paper gives (section 4) are the defaults; numbers it leaves out are
exposed here with the reason for the default in the description.  A joint
parameter (one value per joint) whose paper default has three entries is
extended to ``n`` joints by repeating the pattern: joint ``i`` takes the paper's
value for joint ``((i - 1) mod 3) + 1``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Mapping, Sequence

import numpy as np

from controller.errors import DimensionError, ParameterError
from fmu_src.parameters import SIZES, ParameterDef
from fmu_src.ranges import Range

def _pattern(*values: float) -> Callable[[int, int], tuple[float, ...]]:
    """Default for a joint parameter: the paper's 3-joint values, repeated for ``n`` joints."""
    return lambda n, m: tuple(float(values[i % len(values)]) for i in range(n))


def _scalar(value: float) -> Callable[[int, int], tuple[float, ...]]:
    return lambda n, m: (float(value),)


def _centres(n: int, m: int) -> tuple[float, ...]:
    """Default centres: ``m`` equally spaced values on [-1, 1] ((-1, -0.5, 0, 0.5, 1) for m = 5)."""
    if m == 1:
        return (0.0,)
    return tuple(float(c) for c in np.linspace(-1.0, 1.0, m))


# --- groups shared by several controllers -------------------------------------------------

L1 = ParameterDef(
    "L1", "joint", _pattern(80.0), "1/s",
    "Backstepping gain lambda_q1 of alpha1 = q_d' + L1 z1, eqs. (6), (8); paper section 4: "
    "diag(80, 80, 80).",
    lower=0.0, lower_strict=True,
)
L2 = ParameterDef(
    "L2", "joint", _pattern(60.0), "N.m.s/rad",
    "Backstepping gain lambda_q2 on z2 in the control law (18)/(33); paper section 4: "
    "diag(60, 60, 60) (the second printed diag(40, 40, 40) is read as a typo).",
    lower=0.0,
)
ETA_P = ParameterDef(
    "eta_P", "joint", _pattern(0.5, 0.07, 0.05), "N.m",
    "Gain of the sign term eta_P sgn(z2) of the robust term (37); paper section 4: "
    "diag(0.5, 0.07, 0.05).",
    lower=0.0,
)
XI = ParameterDef(
    "xi", "scalar", _scalar(0.5), "N.m",
    "Gain of the unit-vector term xi z2/||z2|| of the robust term (37). The paper's "
    "xi = sum eta_i ||W_i||^2/4 needs the unknown ideal weights; default 0.5 N.m, the size of "
    "the largest eta_P entry (see the README, section 'The controllers').",
    lower=0.0,
)
RBF_WIDTH = ParameterDef(
    "rbf_width", "scalar", _scalar(1.0), "",
    "Width d of every Gaussian basis function exp(-||s - c_j||^2/(2 d^2)), eq. (22); not given "
    "in the paper. Default 1: on |q_i| <= 1 the best node of Xi_M, Xi_G gives >= 0.27 and along "
    "the paper's trajectory the best node of Xi_C(q, qd) gives >= 0.077, while the five nodes "
    "stay distinct (see the README, section 'The controllers').",
    lower=0.0, lower_strict=True,
)
RBF_CENTRE = ParameterDef(
    "rbf_centre", "node", _centres, "",
    "Centre of RBF node j: every coordinate of the node's centre vector equals this value "
    "(the paper's printed 'initial weights' rows (-1, -0.5, 0, 0.5, 1) read as centres).",
)
BOUNDARY_LAYER = ParameterDef(
    "boundary_layer", "scalar", _scalar(0.0), "rad/s",
    "Boundary layer phi of the discontinuous robust terms: 0 (default) is the paper's law "
    "z2/||z2|| and sgn(z2); phi > 0 uses z2/max(||z2||, phi) and sat(z2/phi).",
    lower=0.0,
)
TAU_LIMIT = ParameterDef(
    "tau_limit", "scalar", _scalar(0.0), "N.m",
    "Symmetric limit on each joint torque, tau_i in [-tau_limit, tau_limit]; 0 (default) means "
    "no limit, as in the paper.",
    lower=0.0,
)
TRAJ_OFFSET = ParameterDef(
    "traj_offset", "joint", _pattern(0.0), "rad",
    "Offset of the desired trajectory q_d = offset + amplitude sin(omega t + phase).",
)
TRAJ_AMPLITUDE = ParameterDef(
    "traj_amplitude", "joint", _pattern(1.0, 0.5, 1.0), "rad",
    "Amplitude of the desired trajectory; paper: q_d = (sin 1.5t, 0.5 sin 2t, sin 1.5t).",
)
TRAJ_OMEGA = ParameterDef(
    "traj_omega", "joint", _pattern(1.5, 2.0, 1.5), "rad/s",
    "Angular frequency of the desired trajectory; paper: (1.5, 2, 1.5) rad/s.",
    lower=0.0,
)
TRAJ_PHASE = ParameterDef(
    "traj_phase", "joint", _pattern(0.0), "rad",
    "Phase of the desired trajectory; paper: 0.",
)
TRAJECTORY = (TRAJ_OFFSET, TRAJ_AMPLITUDE, TRAJ_OMEGA, TRAJ_PHASE)


# --- servo-rate techniques (all off by default: the paper's law) ----------------------------

def _switch(name: str, what: str) -> ParameterDef:
    return ParameterDef(
        name, "scalar", _scalar(0.0), "",
        f"Switch of {what}: false (default) is the paper's law, bit for bit; true switches it on "
        "(see controller.servo for the design rule).",
        lower=0.0, upper=1.0, type="Boolean",
    )


COMMAND_FILTER = _switch(
    "command_filter",
    "command-filtered backstepping (Farrell, Polycarpou, Sharma, Dong 2009): alpha1 is passed "
    "through a second-order filter whose states give alpha1_c and alpha1_c' in place of the "
    "analytic alpha1' (which feeds qd through L1 Mhat), with the filter-error compensation chi1",
)
FILTER_OMEGA = ParameterDef(
    "filter_omega", "scalar", _scalar(200.0), "rad/s",
    "Natural frequency omega_f of the command filter alpha1_c'' = -2 zeta_f omega_f alpha1_c' "
    "- omega_f^2 (alpha1_c - alpha1); used only with command_filter on. Default 200 rad/s: "
    "2.5 L1, well above the reference (2 rad/s), and omega_f dt = 0.2 at the 1 ms RK4 sub-step.",
    lower=0.0, lower_strict=True,
)
FILTER_ZETA = ParameterDef(
    "filter_zeta", "scalar", _scalar(1.0), "",
    "Damping zeta_f of the command filter; used only with command_filter on. Default 1 "
    "(critically damped: no overshoot of alpha1_c).",
    lower=0.0, lower_strict=True,
)
PROJECTION = _switch(
    "projection",
    "the smooth projection operator (Lavretsky & Wise 2013, chapter 11) on every weight "
    "vector W_M[k,j,:], W_C[k,j,:], W_G[k,:], W_F[k,:], which keeps ||W|| <= W_max",
)


def _weight_bound(name: str, default: float, what: str) -> ParameterDef:
    return ParameterDef(
        name, "scalar", _scalar(default), "",
        f"Bound W_max on the Euclidean norm of each weight vector of {what} under the projection "
        "(used only with projection on). Default {default:g}: the value "
        "controller.servo.servo_parameters derives for the paper's tip arm, 2 B / min ||Xi|| "
        "(B the largest entry of the modelled term over the workspace box), rounded.".format(default=default),
        lower=0.0, lower_strict=True,
    )


PROJECTION_TOLERANCE = ParameterDef(
    "projection_tolerance", "scalar", _scalar(0.1), "",
    "Width epsilon of the smooth projection's transition band: the update is untouched for "
    "||W|| <= W_max/sqrt(1 + epsilon) and its outward part removed at ||W|| = W_max; used only "
    "with projection on. Default 0.1: the update is untouched up to 95 % of W_max.",
    lower=0.0, lower_strict=True, upper=1.0,
)
SATURATION = _switch(
    "saturation",
    "the per-joint torque saturation tau_i in [-tau_max[i], tau_max[i]] (with, in the ARNN, no "
    "adaptation from the saturated joints' z2_i)",
)
TAU_MAX = ParameterDef(
    "tau_max", "joint", _pattern(150.0, 60.0, 20.0), "N.m",
    "Actuator torque limit of each joint, used only with saturation on. Default the paper "
    "arm's limits plant.paper.PAPER_TORQUE_LIMITS = (150, 60, 20) N.m.",
    lower=0.0, lower_strict=True,
)
BLEND_TIME = ParameterDef(
    "blend_time", "scalar", _scalar(0.0), "s",
    "Start-up blend-in T_b of the reference from the measured start state q_start, qd_start "
    "(controller.trajectory.blended_trajectory): the controller tracks q_d + beta(t) (e_p + e_v t) "
    "for t < T_b, q_d after. 0 (default): no blend, the paper's reference; "
    "controller.servo.servo_parameters sets it (design rule there).",
    lower=0.0,
)
Q_START = ParameterDef(
    "q_start", "joint", _pattern(0.0), "rad",
    "The arm's position at t = 0 the blend-in starts from (the plant's q0); used only with "
    "blend_time > 0.",
)
QD_START = ParameterDef(
    "qd_start", "joint", _pattern(0.0), "rad/s",
    "The arm's velocity at t = 0 the blend-in starts from (the plant's qd0); used only with "
    "blend_time > 0.",
)
SERVO_ARNN = (COMMAND_FILTER, FILTER_OMEGA, FILTER_ZETA, PROJECTION,
              _weight_bound("W_max_M", 30.0, "W_M"), _weight_bound("W_max_C", 2700.0, "W_C"),
              _weight_bound("W_max_G", 400.0, "W_G"), _weight_bound("W_max_F", 330.0, "W_F"),
              PROJECTION_TOLERANCE, SATURATION, TAU_MAX, BLEND_TIME, Q_START, QD_START)
SERVO_STATIC = (SATURATION, TAU_MAX)

# --- the ARNN on an arm whose joints differ (servo variant; defaults: the paper's law) -------

#: The servo variant's network inputs and per-joint adaptation rates.  Their defaults (offset 0,
#: ranges 1, factors 1) change no value: (q - 0) / 1 = q and k 1 = k exactly, so the paper's
#: law stays bit for bit.  controller.servo.servo_parameters(..., joint_scaling=True) sets them
#: for a 6- or 7-axis arm (see controller.servo, "Arms whose joints differ").
ARNN_ARM = (
    ParameterDef(
        "rbf_q_offset", "joint", _pattern(0.0), "rad",
        "Centre o of the ARNN's scaled position input s_q = (q - o)/rho_q of Xi_M, Xi_G and Xi_C. "
        "Default 0 (with rho_q = 1 the paper's unscaled q, bit for bit); the servo design of an arm "
        "sets the trajectory's offset, so the orbit is centred on the diagonal centres.",
    ),
    ParameterDef(
        "rbf_q_range", "joint", _pattern(1.0), "rad",
        "Half-range rho_q of the ARNN's scaled position input s_q = (q - o)/rho_q. Default 1 (the "
        "paper's unscaled q); the servo design of an arm sets the trajectory's amplitude, so the "
        "orbit fills [-1, 1] in every joint, the span of the default centres.",
        lower=0.0, lower_strict=True,
    ),
    ParameterDef(
        "rbf_qd_range", "joint", _pattern(1.0), "rad/s",
        "Half-range rho_qd of the ARNN's scaled velocity input s_qd = qd/rho_qd of Xi_C and Xi_F. "
        "Default 1 (the paper's unscaled qd); the servo design of an arm sets the trajectory's peak "
        "speed amplitude * omega.",
        lower=0.0, lower_strict=True,
    ),
    ParameterDef(
        "state_time_shift", "scalar", _scalar(0.0), "s",
        "Delay delta of the reference in the servo variant's state equations (weights and command "
        "filter): x' = f(t - delta, x, u, p), the outputs still at t. Default 0 (the paper's law). "
        "With delta = h/2 the held-input RK4 step over [t_k, t_k + h] integrates them about the "
        "sample t_k, where the measurement was taken, instead of its midpoint: without it the "
        "adaptation's integral action nulls the error at mid-step and the arm leads the reference by "
        "h/2 (controller.servo, 'What the ARNN's error is made of at a servo rate').",
        lower=0.0,
    ),
    # k_joint, the per-joint rate factor, is K_JOINT below (a reading of the paper as well)
)


def _rate(name: str, value: float, what: str) -> ParameterDef:
    return ParameterDef(
        name, "scalar", _scalar(value), "",
        f"Adaptation rate of {what} in the e-modification law (38); paper section 4 "
        "'K_M = K_C = K_G = K_F = diag(15, 25, 25, 20)' read as k_M, k_C, k_G, k_F.",
        lower=0.0,
    )


K_JOINT = ParameterDef(
    "k_joint", "joint", _pattern(1.0), "",
    "Per-joint factor on the adaptation rates of (38): row k of every network (the weights z2_k "
    "drives: W_M[k,j,:], W_C[k,j,:], W_G[k,:], W_F[k,:]) adapts at k_M k_joint[k], k_C k_joint[k], "
    "k_G k_joint[k], k_F k_joint[k]. Default 1: the paper's K_M = K_C = K_G = K_F = "
    "diag(15, 25, 25, 20) read as the four rates k_M, k_C, k_G, k_F. k_M = k_C = k_G = k_F = 1 with "
    "k_joint = (15, 25, 25) is the other reading: one diagonal rate matrix per joint, shared by the "
    "four networks, its fourth entry dropped (cosim.experiments.readings, 'rates'). ARNNServoController "
    "only: a rate per row instead of per network costs the paper's weight derivatives 1027 instead of "
    "896 CasADi operations after common-subexpression elimination (+15 %) for a factor that is 1 in "
    "its law. The servo design of an arm (controller.servo, joint_scaling=True) sets each joint's "
    "inertia scale, so a wrist learns at its own pace and not at the shoulder's.",
    lower=0.0,
)
W0 = ParameterDef(
    "W0", "node", lambda n, m: (0.0,) * m, "",
    "Initial value of node l of every weight vector (W_M[k,j,l], W_C[k,j,l], W_G[k,l], W_F[k,l] "
    "start at W0[l]). Default 0: the paper's printed 'initial weights' rows read as the centres "
    "(rbf_centre) and the weights starting at 0. W0 = (-1, -0.5, 0, 0.5, 1) is the other reading: "
    "the printed rows as the initial weights (cosim.experiments.readings, 'rows').",
)


def _emod(name: str, what: str) -> ParameterDef:
    return ParameterDef(
        name, "scalar", _scalar(0.5), "s/rad",
        f"e-modification gain of {what} in (38) (leakage -eta k ||z2|| W); paper: 0.5.",
        lower=0.0,
    )


ARNN_PARAMETERS: tuple[ParameterDef, ...] = (
    L1, L2,
    _rate("k_M", 15.0, "W_M"), _rate("k_C", 25.0, "W_C"),
    _rate("k_G", 25.0, "W_G"), _rate("k_F", 20.0, "W_F"),
    _emod("eta_M", "W_M"), _emod("eta_C", "W_C"), _emod("eta_G", "W_G"), _emod("eta_F", "W_F"),
    ETA_P, XI, RBF_WIDTH, RBF_CENTRE, BOUNDARY_LAYER, TAU_LIMIT, *TRAJECTORY, W0,
)
#: The ARNN with the servo-rate techniques compiled in (``ARNNServoController``): the paper's
#: parameters, the per-joint rate factor, then the techniques' (every switch off by default), then
#: the network's input scaling for arms whose joints differ (every default the paper's law).
ARNN_SERVO_PARAMETERS: tuple[ParameterDef, ...] = (*ARNN_PARAMETERS, K_JOINT, *SERVO_ARNN, *ARNN_ARM)

RBFNN_PARAMETERS: tuple[ParameterDef, ...] = (
    replace(L1, description="Filtered-error gain Lambda of r = z1' + Lambda z1 (= z2), Lewis "
            "form of RBFNN [3]; default the ARNN's L1 = 80."),
    replace(L2, description="Gain K_v on r in tau = W Xi(s) + K_v r + z1 + v, Lewis form of RBFNN "
            "[3]; default the ARNN's L2 = 60, so the part without the network is the PD "
            "baseline's L2 z2 + z1."),
    ParameterDef(
        "k_W", "scalar", _scalar(100.0), "N.m/rad",
        "Adaptation rate F of W' = k_W Xi r^T - eta_W k_W ||r|| W (Lewis form of RBFNN [3]). "
        "With r ~ (f - W Xi)/K_v the law is a gradient descent on the network error with rate "
        "k_W ||Xi||^2 / K_v per second along Xi. Default 100, measured on the paper's run "
        "(benchmarks/rbfnn_learning.py, h = 1e-5 s, disturbance on): the network then carries 93 % "
        "of the joint-1 torque after 2 s and its error against M qdd_d + C qd + G + F falls 6.8x "
        "from the first second to the last five; 50 learns too slowly (2.8x), 200 makes weights and "
        "arm oscillate (torque RMS 95 N.m for a 31 N.m term).",
        lower=0.0,
    ),
    ParameterDef(
        "eta_W", "scalar", _scalar(1e-3), "1/(N.m)",
        "e-modification gain kappa of the RBFNN weight law. At equilibrium Xi r^T = eta_W ||r|| W, "
        "so the weights are held to ||W|| <~ ||Xi|| / eta_W: the ARNN's 0.5 would cap them near "
        "2 N.m, far below the ~40 N.m of gravity on joint 1. Default 1e-3: the cap ||Xi||^2/eta_W "
        "is then 2000-5600 N.m on the paper's orbit (||Xi||^2 = 2-5.6 there), 50-100 times the "
        "term, the leakage slows the learning by only eta_W y_hat/||Xi||^2 (about 1 %), and it is "
        "still > 0, so the weights stay bounded (Lewis's e-modification).",
        lower=0.0,
    ),
    replace(ETA_P, description="Gain of the sign term eta_P sgn(r) of the robust term v, the "
            "ARNN's (37) with z2 = r; default the ARNN's diag(0.5, 0.07, 0.05)."),
    replace(XI, description="Gain of the unit-vector term xi r/||r|| of the robust term v, the "
            "ARNN's (37) with z2 = r; default the ARNN's 0.5 N.m."),
    ParameterDef(
        "rbf_q_offset", "joint", _pattern(0.0), "rad",
        "Centre o of the RBFNN's scaled input s = (q - o)/rho; default the paper's trajectory "
        "offset 0, so the orbit is centred in the lattice. Change it with traj_offset.",
    ),
    ParameterDef(
        "rbf_q_range", "joint", _pattern(1.0, 0.5, 1.0), "rad",
        "Half-range rho of the RBFNN's scaled input s = (q - o)/rho; default the paper's "
        "trajectory amplitudes (1, 0.5, 1) rad, so q_d maps onto [-1, 1], the span of the "
        "default levels rbf_centre. Change it with traj_amplitude.",
        lower=0.0, lower_strict=True,
    ),
    replace(RBF_WIDTH, default=_scalar(0.5), description="Width d of the RBFNN's Gaussian nodes "
            "exp(-||s - c_l||^2/(2 d^2)) in the scaled input s. Default 0.5, the spacing of the "
            "default levels: a node is exp(-1/2) = 0.61 of its peak at its neighbours' centres "
            "along each axis, so no point of [-1, 1]^n is far from a node and least squares "
            "fits M qdd_d + C qd_d + G along the paper's trajectory to 1.4, 1.5, 3.4 % RMS per "
            "joint; narrower widths leave holes, wider ones make the nodes nearly collinear and "
            "slow the learning of the weights (along a 1-D sweep the slowest direction of the "
            "averaged regressor is already 25 times slower at 0.5 than at 0.25; the network's "
            "output, the fast direction, still learns within a second)."),
    replace(RBF_CENTRE, description="Level j of the RBFNN's lattice: node l has the centre "
            "(c_j1, ..., c_jn), every combination of levels over the n scaled positions "
            "(m^n nodes). Default m = 5 levels equally spaced on [-1, 1], the box the scaled "
            "trajectory fills."),
    BOUNDARY_LAYER, TAU_LIMIT, *TRAJECTORY,
)

BACKSTEPPING_PARAMETERS: tuple[ParameterDef, ...] = (
    L1, L2,
    replace(ETA_P, description="Gain of the sign term eta_P sgn(z2) of tau_SMC in law (18); "
            "default the ARNN's diag(0.5, 0.07, 0.05); 0 gives the pure model-based law."),
    replace(XI, default=_scalar(0.0), description="Gain of the unit-vector term xi z2/||z2|| of "
            "tau_SMC in law (18); default 0: with the true model there is no network error to "
            "cover."),
    BOUNDARY_LAYER, TAU_LIMIT, *TRAJECTORY,
)
BACKSTEPPING_SERVO_PARAMETERS: tuple[ParameterDef, ...] = (*BACKSTEPPING_PARAMETERS, *SERVO_STATIC)

PD_PARAMETERS: tuple[ParameterDef, ...] = (
    L1,
    replace(L2, description="Gain on z2 in tau = L2 z2 + z1 (the ARNN's law (33) without "
            "y_hat and tau_SMC); default the ARNN's 60."),
    TAU_LIMIT, *TRAJECTORY,
)
PD_SERVO_PARAMETERS: tuple[ParameterDef, ...] = (*PD_PARAMETERS, *SERVO_STATIC)

#: Parameter table of each controller, by FMU model identifier.
TABLES: Mapping[str, tuple[ParameterDef, ...]] = {
    "ARNNController": ARNN_PARAMETERS,
    "RBFNNController": RBFNN_PARAMETERS,
    "BacksteppingController": BACKSTEPPING_PARAMETERS,
    "PDController": PD_PARAMETERS,
    "ARNNServoController": ARNN_SERVO_PARAMETERS,
    "BacksteppingServoController": BACKSTEPPING_SERVO_PARAMETERS,
    "PDServoController": PD_SERVO_PARAMETERS,
}
#: The servo variant of each controller that has one (the techniques compiled in).
SERVO_VARIANT: Mapping[str, str] = {"ARNNController": "ARNNServoController",
                                    "BacksteppingController": "BacksteppingServoController",
                                    "PDController": "PDServoController"}


def table(controller: str) -> tuple[ParameterDef, ...]:
    """The parameter table of ``controller`` (a model identifier such as ``"ARNNController"``)."""
    try:
        return TABLES[controller]
    except KeyError:
        raise ParameterError(
            f"unknown controller {controller!r}: use one of {sorted(TABLES)}"
        ) from None


def check_dimensions(n: int, m: int) -> None:
    """Refuse ``n < 1`` joints or ``m < 1`` RBF nodes."""
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise DimensionError(f"number of joints n = {n!r}: give an integer >= 1")
    if not (isinstance(m, (int, np.integer)) and m >= 1):
        raise DimensionError(f"number of RBF nodes m = {m!r}: give an integer >= 1")


def split(controller: str, p, n: int, m: int) -> dict:
    """Cut a parameter vector into named pieces (column slices; SX, MX or numpy).

    Parameters
    ----------
    controller
        Model identifier.
    p
        Parameter vector in table order, length :func:`size`.
    n, m
        Joints and RBF nodes.

    Returns
    -------
    dict
        ``name -> p[a:b]`` for vector parameters, ``name -> p[a]`` for scalars.
    """
    out = {}
    k = 0
    for d in table(controller):
        length = d.length(n, m)
        out[d.name] = p[k] if d.size == "scalar" else p[k:k + length]
        k += length
    return out


def size(controller: str, n: int, m: int) -> int:
    """Length of the parameter vector of ``controller``."""
    return sum(d.length(n, m) for d in table(controller))


@dataclass(frozen=True)
class ParameterSet:
    """A validated set of values for one controller's parameters.

    Build it with :meth:`default` and change it with :meth:`replace`; every
    value is checked against the table's range.

    Examples
    --------
    >>> p = ParameterSet.default("ARNNController").replace(L2=40.0, rbf_width=0.8)
    >>> p.flat()["L2[3]"]
    40.0
    """

    controller: str
    n: int
    m: int
    values: tuple[tuple[str, tuple[float, ...]], ...]

    def __post_init__(self) -> None:
        check_dimensions(self.n, self.m)
        defs = table(self.controller)
        names = [name for name, _ in self.values]
        if names != [d.name for d in defs]:
            raise ParameterError(
                f"{self.controller}: parameters {names} do not match the table "
                f"{[d.name for d in defs]}; build sets with ParameterSet.default(...)"
            )
        for d, (_, vals) in zip(defs, self.values):
            if len(vals) != d.length(self.n, self.m):
                raise ParameterError(
                    f"{self.controller} parameter {d.name!r} has {len(vals)} values; it needs "
                    f"{d.length(self.n, self.m)} (one per {d.size if d.size != 'scalar' else 'value'})"
                )
            for fmu_name, v in zip(d.fmu_names(self.n, self.m), vals):
                Range(d.lower, d.upper, d.lower_strict).check(fmu_name, v, owner=self.controller)

    @classmethod
    def default(cls, controller: str, n: int = 3, m: int = 5) -> "ParameterSet":
        """The defaults of ``controller`` for ``n`` joints and ``m`` RBF nodes."""
        check_dimensions(n, m)
        return cls(controller, n, m, tuple((d.name, d.default(n, m)) for d in table(controller)))

    def replace(self, **changes: float | Sequence[float]) -> "ParameterSet":
        """A copy with some parameters changed.

        A scalar given for a joint or node parameter sets every entry; a
        sequence must have the parameter's length.
        """
        defs = {d.name: d for d in table(self.controller)}
        unknown = sorted(set(changes) - set(defs))
        if unknown:
            raise ParameterError(
                f"{self.controller} has no parameter(s) {unknown}; its parameters are "
                f"{sorted(defs)}"
            )
        new = []
        for name, vals in self.values:
            if name in changes:
                given = np.atleast_1d(np.asarray(changes[name], dtype=float))
                if given.ndim != 1:
                    raise ParameterError(f"{self.controller} parameter {name!r}: give a number or a 1-D sequence")
                length = defs[name].length(self.n, self.m)
                if given.size == 1 and length > 1:
                    given = np.full(length, given[0])
                vals = tuple(float(v) for v in given)
            new.append((name, vals))
        return ParameterSet(self.controller, self.n, self.m, tuple(new))

    def __getitem__(self, name: str) -> np.ndarray:
        for key, vals in self.values:
            if key == name:
                return np.array(vals)
        raise ParameterError(f"{self.controller} has no parameter {name!r}")

    def flat(self) -> dict[str, float]:
        """FMU variable name -> value, for example ``{"L1[1]": 80.0, ..., "xi": 0.5}``."""
        out: dict[str, float] = {}
        for d, (_, vals) in zip(table(self.controller), self.values):
            out.update(zip(d.fmu_names(self.n, self.m), vals))
        return out

    def vector(self) -> np.ndarray:
        """The parameter vector ``p`` in table order, as the symbolic functions take it."""
        return np.concatenate([np.asarray(vals, dtype=float) for _, vals in self.values])


def parameter_values(
    controller: str = "ARNNController", n: int = 3, m: int = 5, **changes: float | Sequence[float]
) -> dict[str, float]:
    """FMU parameter name -> value for ``controller``: the defaults with ``changes`` applied.

    This is the dictionary the co-simulation master sets on the FMU.

    Examples
    --------
    >>> parameter_values("PDController", L2=40.0)["L2[1]"]
    40.0
    """
    return ParameterSet.default(controller, n, m).replace(**changes).flat()


def xi_from_weight_bounds(eta: Sequence[float], weight_norms: Sequence[float]) -> float:
    """The paper's robust gain from bounds on the ideal weight norms, eq. (37).

    .. math::

        \\xi = \\sum_{i \\in \\{M, C, G, F\\}} \\frac{\\eta_i \\|W_i\\|^2}{4}

    Parameters
    ----------
    eta
        ``(eta_M, eta_C, eta_G, eta_F)``.
    weight_norms
        Bounds on the Frobenius norms of the ideal weights ``(W_M, W_C, W_G, W_F)``.
    """
    eta_a = np.asarray(eta, dtype=float)
    w = np.asarray(weight_norms, dtype=float)
    if eta_a.shape != (4,) or w.shape != (4,) or np.any(eta_a < 0) or np.any(w < 0):
        raise ParameterError("xi_from_weight_bounds takes four eta >= 0 and four norm bounds >= 0")
    return float(np.sum(eta_a * w**2) / 4.0)
