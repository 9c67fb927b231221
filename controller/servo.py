"""Parameters of the ARNN (and its baselines) for a real servo rate: a sampling period ``h`` and torque limits.

The paper's law is designed in continuous time; sampled at ``h`` it is stable
only for ``h`` below about 36 us (the ``Mhat alpha1'`` term's start-up).
:func:`servo_parameters` gives, for a sampling period ``h`` and per-joint
torque limits, the parameter changes that switch on the techniques of
:mod:`controller.techniques` and set the gains from the arm's model bounds
and ``h`` by the rules below.  Every value is an ordinary parameter of the
same controller FMU; the defaults (no changes) remain the paper's law.

Design rules (``margin`` = ``m_h``, default 2.5; the bounds over the workspace
box of :func:`workspace_bounds`):

``L2`` (PD part)
    A zero-order-held double integrator ``M q'' = -K_d qd - K_p q`` is stable
    at ``h`` only if ``h < 2 / lambda_max(M^-1 K_d)`` (the Jury condition at
    ``z = -1`` of its loop matrix).  For PD and for the ARNN (whose
    ``Mhat alpha1_c'`` term is low-passed by the command filter and adds no
    velocity gain above ``omega_f``) ``K_d = L2``:
    ``L2 = 2 lambda_min(M) / (m_h h)``, so the loop's own limit is ``m_h h``.
    For the exact-model backstepping, ``K_d = L2 + M L1``:
    ``L2 = lambda_min(M) (2 / (m_h h) - L1)``.
``L1``
    The paper's 80 1/s, capped by the second Jury bound ``h < 2 / L1`` with the
    same margin: ``L1 = min(80, 2 / (m_h h))``.
``command_filter``, ``filter_omega``, ``filter_zeta``
    On, ``omega_f = min(2.5 L1, 0.2 / h)`` (faster than the ``z1`` loop, as
    Farrell et al. 2009 require, and ``omega_f h <= 0.2``: well inside the
    Nyquist band and accurately integrated by the runtime's RK4), ``zeta_f = 1``.
``boundary_layer``
    ``phi = 2 (xi + max eta_P) / L2``: inside the layer the robust terms act
    as a gain ``(xi + eta_P) / phi <= L2 / 2`` on ``z2``, which the margin of
    ``L2`` absorbs; outside it they are the paper's terms.
``projection``, ``W_max_*``, ``eta_*``
    On, with ``W_max = 2 B / min ||Xi||``: ``B`` the largest entry of ``M``,
    ``C``, ``G`` or ``F`` over the workspace box, ``min ||Xi||`` the smallest
    basis norm there, so a weight vector reproducing the largest entry lies in
    the ball with a factor 2 to spare.  The e-modification is switched off
    (``eta_* = 0``): the projection bounds the weights, and the leakage
    ``eta k ||z2|| W`` would cap them near ``||Xi|| / eta`` (about 2 for the
    paper's ``eta = 0.5``), far below what gravity needs.
``k_C``, ``k_G``, ``k_F``
    The gradient law closes a loop ``M z2'' + L2 z2' + k ||phi||^2 z2 = 0``
    (``phi`` the regressor: ``Xi`` times ``alpha1`` for ``C``, ``Xi`` for
    ``G, F``); its damping ``L2 / (2 sqrt(lambda_max(M) k ||phi||^2))`` is kept
    at ``zeta_a = 0.5`` or more: ``k = L2^2 / (4 zeta_a^2 lambda_max(M) ||phi||^2_max)``,
    with ``|alpha1| <= max |q_d'|`` for ``C``.
``k_M``
    Its regressor is ``Xi alpha1_c'``, and ``alpha1_c'`` reaches
    ``s_M = L1 ||z2(0)||_inf + max |q_d''|`` at start-up; the loop
    ``k_M ||Xi||^2 s_M^2`` is kept below the sampled limit of the PD part:
    ``k_M = 2 L2 / (m_h h ||Xi||^2_max s_M^2)``.
``saturation``, ``tau_max``
    On, at the given limits or the arm's ``tau_max`` (plant data).
``blend_time``, ``q_start``, ``qd_start`` (the ARNN; :func:`startup_blend`)
    The reference is blended in from the arm's start state ``q0, qd0`` over
    :data:`BLEND_TIME` = 1.5 s (:func:`controller.trajectory.blended_trajectory`): the law starts at
    zero tracking error instead of at ``z2(0) = 9.5`` rad/s, which at the design's ``L2`` asks for
    several times the torque limits and rode them, switching between ``+tau_max`` and
    ``-tau_max``, for most of the first second.  With the start-up no longer exciting the networks,
    the adaptation damping of the rule for ``k_C, k_G, k_F`` below is :data:`BLENDED_DAMPING` =
    0.4 instead of 0.5 (rates 1.56 times higher), which gives back the tracking the large start-up
    error bought.  Measured at 1 ms (:mod:`cosim.studies` servo start-up, 10 s, disturbance on):
    no torque sample at a limit on any joint, at any time (the largest 142, 53, 12 N m against
    150, 60, 20), and RMS errors over 5-10 s of 0.88, 0.95, 1.06 times the design without the
    blend (which touched the limits 253, 242 and 0 times after 0.2 s, changing sign between them).
    ``k_M`` keeps its rule: its ``s_M`` bound is the start-up's ``alpha1'`` without the blend.

What limits the sampled paper law, by measurement (``benchmarks/servo_study.py``:
tip arm, disturbance on, 10 s at h = 1 ms, the design with one piece taken back):

* the paper's law diverges within 2 ms; with the saturation alone it stays
  bounded but rides the torque limits (errors of 0.1-0.3 rad);
* ``L2 = 60`` exceeds the PD part's limit ``2 lambda_min(M) / L2 = 0.92 ms``:
  the loop chatters at the limits of joints 1 and 3;
* the ``M``-network's adaptation at start-up is the decisive limit: its loop
  gain is ``k_M ||Xi||^2 |alpha1'|^2`` with ``alpha1' ~ L1 z2(0) ~ 760 rad/s^2``;
  the paper's ``k_M = 15`` diverges (t = 0.85 s), ten times the rule's value
  rides the limits, with or without the command filter;
* the e-modification (``eta = 0.5``) keeps the design stable but caps the
  weights near ``||Xi|| / eta``: 4.3 times the tracking error of joint 1;
* the command filter, the projection and the boundary layer change little at
  1 ms (without the filter the largest stable step is 2.25 ms instead of
  2.30 ms; the projection's bound is not reached in this run, it is what
  bounds the weights once the e-modification is off).

Result of the design at 1 ms (same benchmark): RMS tracking error over 5-10 s
of 3.2e-3, 1.3e-3, 6.0e-4 rad (0.78, 0.97, 1.50 times the paper's law at
h = 1e-5 s; 0.19, 0.26, 0.36 times the re-tuned PD), every torque within the
limits, and a largest stable step of 2.30 ms (64 times the paper law's 36 us).
On the rod arm (``lambda_min(M)`` 3.7 times smaller, so ``L2 = 6``) the design is
stable up to 2.38 ms (the paper's law: 21 us), with 4-7 times the paper law's
error; there the command filter matters: without it the limit drops to 1.80 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from controller.errors import ParameterError
from controller.parameters import SERVO_VARIANT, ParameterSet

#: The sampled-data margin: the designed loop's own limit is ``margin * h``.
DEFAULT_MARGIN = 2.5
#: Damping of the adaptation loops (rule for k_C, k_G, k_F).
ADAPTATION_DAMPING = 0.5
#: The ARNN's start-up blend-in time (s) (module docstring).
BLEND_TIME = 1.5
#: The adaptation damping of the rule for k_C, k_G, k_F with the blend-in (module docstring).
BLENDED_DAMPING = 0.4


@dataclass(frozen=True)
class WorkspaceBounds:
    """Bounds of the arm's model over the workspace box, for the design rules.

    Attributes
    ----------
    lambda_min, lambda_max
        Extreme eigenvalues of ``M(q)`` (kg m^2).
    M_max, C_max, G_max, F_max
        Largest absolute entry of ``M``, ``C``, ``G``, ``F``.
    Xi_q_min, Xi_C_min
        Smallest norm of ``Xi(q)`` and of ``Xi_C(q, qd)``; ``Xi_F_min`` of ``Xi_F(qd)``.
    Xi_q_max2, Xi_C_max2, Xi_F_max2
        Largest squared norms.
    """

    lambda_min: float
    lambda_max: float
    M_max: float
    C_max: float
    G_max: float
    F_max: float
    Xi_q_min: float
    Xi_C_min: float
    Xi_F_min: float
    Xi_q_max2: float
    Xi_C_max2: float
    Xi_F_max2: float


def _basis(s: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    diff = s[:, None, :] - centres[None, :, None]
    return np.exp(-np.sum(diff * diff, axis=2) / (2.0 * width * width))


def workspace_bounds(arm, params: ParameterSet, samples: int = 3000, seed: int = 0) -> WorkspaceBounds:
    """The model bounds over the box ``|q_i - o_i| <= a_i + 0.2``, ``|qd_i| <= a_i w_i + 0.5``.

    ``o, a, w`` are the reference's offset, amplitude and frequency (the
    parameters of ``params``); the box is sampled at ``samples`` seeded points
    plus its corners.  ``arm`` is a :class:`plant.SymbolicModel`.
    """
    n = params.n
    o, a, w = params["traj_offset"], params["traj_amplitude"], params["traj_omega"]
    q_half = np.abs(a) + 0.2
    qd_half = np.abs(a * w) + 0.5
    rng = np.random.default_rng(seed)
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * n)).reshape(n, -1).T
    unit = np.vstack([rng.uniform(-1, 1, (samples, n)), corners])
    qs = o + unit * q_half
    qds = rng.uniform(-1, 1, (len(qs), n)) * qd_half
    qds[-len(corners):] = corners * qd_half
    N = len(qs)

    def stacked(fun, *args) -> np.ndarray:
        # one mapped evaluation over all samples (the same function per column, so the same
        # values as N separate calls): N x rows x cols
        out = np.asarray(fun.map(N)(*[a.T for a in args]), float)
        cols = out.shape[1] // N
        return out.reshape(out.shape[0], N, cols).transpose(1, 0, 2)

    M = stacked(arm.M, qs)
    ev = np.linalg.eigvalsh(0.5 * (M + M.transpose(0, 2, 1)))
    lam_lo, lam_hi = float(ev[:, 0].min()), float(ev[:, -1].max())
    M_max = float(np.max(np.abs(M)))
    C_max = float(np.max(np.abs(stacked(arm.C, qs, qds))))
    G_max = float(np.max(np.abs(stacked(arm.G, qs))))
    F_max = float(np.max(np.abs(stacked(arm.F, qds))))
    c, d = params["rbf_centre"], float(params["rbf_width"][0])
    Xq = _basis(qs, c, d)
    XC = _basis(np.hstack([qs, qds]), c, d)
    XF = _basis(qds, c, d)
    nq, nC, nF = (np.sqrt(np.sum(X * X, axis=1)) for X in (Xq, XC, XF))
    return WorkspaceBounds(lam_lo, lam_hi, M_max, C_max, G_max, F_max,
                           float(nq.min()), float(nC.min()), float(nF.min()),
                           float(np.max(nq) ** 2), float(np.max(nC) ** 2), float(np.max(nF) ** 2))


def _check(h: float, margin: float, tau_max, n: int) -> np.ndarray | None:
    if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
        raise ParameterError(f"sampling period h = {h!r}: give a finite number > 0 (s)")
    if not (math.isfinite(margin) and margin > 1):
        raise ParameterError(f"margin = {margin!r}: give a finite number > 1 (the loop's limit is margin * h)")
    if tau_max is None:
        return None
    lim = np.atleast_1d(np.asarray(tau_max, dtype=float))
    if lim.size == 1:
        lim = np.full(n, lim[0])
    if lim.shape != (n,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
        raise ParameterError(f"tau_max = {tau_max!r}: give {n} finite torque limits > 0 (N.m)")
    return lim


def _arm_limits(arm) -> np.ndarray:
    man = getattr(arm, "manipulator", None)
    lim = getattr(man, "tau_max", None)
    if lim is None:
        raise ParameterError(
            "the arm declares no torque limits (Manipulator.tau_max is None): pass tau_max=..."
        )
    return np.asarray(lim, dtype=float)


def servo_parameters(h: float, tau_max: float | Sequence[float] | None = None, arm=None,
                     controller: str = "ARNNController", margin: float = DEFAULT_MARGIN,
                     n: int = 3, m: int = 5) -> dict[str, float | tuple[float, ...]]:
    """The parameter changes of the servo-rate design of ``controller`` for period ``h`` (module docstring).

    Parameters
    ----------
    h
        Sampling (communication) period, s.
    tau_max
        Per-joint torque limits (N.m); default the arm's ``tau_max``
        (``plant.paper.PAPER_TORQUE_LIMITS`` for the paper's arm).
    arm
        The :class:`plant.SymbolicModel` the bounds come from (default
        ``plant.paper_arm()``); only bounds of its ``M, C, G, F`` are used.
    controller
        ``"ARNNController"``, ``"PDController"`` or ``"BacksteppingController"`` (or their servo
        variants, :data:`controller.parameters.SERVO_VARIANT`).
    margin
        ``m_h > 1``: the designed PD part's own sampled limit is ``m_h h``.
    n, m
        Joints and RBF nodes.

    Returns
    -------
    dict
        ``name -> value`` for ``ParameterSet.replace`` of the servo variant (or
        ``parameter_values(SERVO_VARIANT[controller], **changes)``): the techniques are compiled in
        only there.

    Examples
    --------
    >>> from controller.servo import servo_parameters
    >>> from controller.parameters import ParameterSet
    >>> ps = ParameterSet.default("ARNNServoController").replace(**servo_parameters(1e-3))  # doctest: +SKIP
    """
    return {k: (tuple(float(x) for x in v) if isinstance(v, tuple) else float(v))
            for k, v in _design(h, tau_max, arm, controller, margin, n, m).items()}


def _design(h, tau_max, arm, controller, margin, n, m) -> dict:
    lim = _check(h, margin, tau_max, n)
    if arm is None:
        import plant

        arm = plant.paper_arm()
    if lim is None:
        lim = _arm_limits(arm)
    controller = {v: k for k, v in SERVO_VARIANT.items()}.get(controller, controller)
    if controller not in SERVO_VARIANT:
        raise ParameterError(f"servo_parameters: no servo design for {controller!r}; use ARNNController, "
                             "PDController or BacksteppingController (or their servo variants)")
    base = ParameterSet.default("ARNNController", n, m)
    b = workspace_bounds(arm, base)
    L1 = min(float(np.max(base["L1"])), 2.0 / (margin * h))
    out: dict[str, float | tuple[float, ...]] = {"saturation": 1.0, "tau_max": tuple(map(float, lim)), "L1": L1}
    if controller == "PDController":
        out["L2"] = 2.0 * b.lambda_min / (margin * h)
        return out
    if controller == "BacksteppingController":
        L2 = b.lambda_min * (2.0 / (margin * h) - L1)
        if L2 <= 0:
            raise ParameterError(f"h = {h:g} s is too long for the backstepping's L1 = {L1:g}: L1 h >= 2/margin")
        out["L2"] = L2
        ps = ParameterSet.default(controller, n)
        out["boundary_layer"] = 2.0 * (float(ps["xi"][0]) + float(np.max(ps["eta_P"]))) / L2
        return out
    L2 = 2.0 * b.lambda_min / (margin * h)
    xi, eta_P = float(base["xi"][0]), float(np.max(base["eta_P"]))
    qd_d_max = float(np.max(np.abs(base["traj_amplitude"] * base["traj_omega"])))
    qdd_d_max = float(np.max(np.abs(base["traj_amplitude"] * base["traj_omega"] ** 2)))
    z2_0 = _initial_z2(arm, base, L1)
    s_M = L1 * z2_0 + qdd_d_max
    damp = L2 * L2 / (4.0 * BLENDED_DAMPING ** 2 * b.lambda_max)
    out.update({
        "L2": L2,
        "command_filter": 1.0,
        "filter_omega": min(2.5 * L1, 0.2 / h),
        "filter_zeta": 1.0,
        "boundary_layer": 2.0 * (xi + eta_P) / L2,
        "projection": 1.0,
        "eta_M": 0.0, "eta_C": 0.0, "eta_G": 0.0, "eta_F": 0.0,
        "W_max_M": 2.0 * b.M_max / b.Xi_q_min,
        "W_max_C": 2.0 * b.C_max / b.Xi_C_min,
        "W_max_G": 2.0 * b.G_max / b.Xi_q_min,
        "W_max_F": 2.0 * b.F_max / b.Xi_F_min,
        "k_M": 2.0 * L2 / (margin * h * b.Xi_q_max2 * s_M * s_M),
        "k_C": damp / (b.Xi_C_max2 * qd_d_max * qd_d_max),
        "k_G": damp / b.Xi_q_max2,
        "k_F": damp / b.Xi_F_max2,
        **startup_blend(arm, n),
    })
    return out


def startup_blend(arm, n: int, blend_time: float = BLEND_TIME) -> dict[str, float | tuple[float, ...]]:
    """The ARNN's start-up blend-in (module docstring): ``blend_time`` and the arm's start state
    ``q0, qd0`` as ``q_start, qd_start`` (:func:`controller.trajectory.blended_trajectory`)."""
    man = getattr(arm, "manipulator", None)
    q0 = np.broadcast_to(np.asarray(getattr(man, "q0", 0.0), float), (n,))
    qd0 = np.broadcast_to(np.asarray(getattr(man, "qd0", 0.0), float), (n,))
    return {"blend_time": float(blend_time), "q_start": tuple(map(float, q0)), "qd_start": tuple(map(float, qd0))}


def _initial_z2(arm, params: ParameterSet, L1: float) -> float:
    """``||z2(0)||_inf = ||q_d'(0) + L1 (q_d(0) - q(0)) - qd(0)||_inf`` from the arm's initial state."""
    man = getattr(arm, "manipulator", None)
    n = params.n
    q0 = np.asarray(getattr(man, "q0", np.zeros(n)), float)
    qd0 = np.asarray(getattr(man, "qd0", np.zeros(n)), float)
    o, a, w, ph = (params[k] for k in ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase"))
    q_d0 = o + a * np.sin(ph)
    qd_d0 = a * w * np.cos(ph)
    return float(np.max(np.abs(qd_d0 + L1 * (q_d0 - q0) - qd0)))
