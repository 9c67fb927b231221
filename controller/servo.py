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
    ``s_M = L1 z2_s + max |q_d''|`` at start-up, with ``z2_s`` the start-up error: the
    larger of ``||z2(0)||_inf`` and the sag ``max_k G_max,k / L2_k`` of an arm started on
    the reference (``z2(0) = 0``), which the PD part alone holds against gravity with
    ``L2 z2 = G`` until the G-network has learnt it; the loop ``k_M ||Xi||^2 s_M^2`` is kept
    below the sampled limit of the PD part: ``k_M = 2 L2 / (m_h h ||Xi||^2_max s_M^2)``.
    (For the paper's arms ``||z2(0)||_inf = 9.5 rad/s`` exceeds the sag, 2.7 and 7.0 rad/s.)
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
    The joint-scaled design (``joint_scaling``, below) starts its arm on the reference: it has no
    blend, and keeps :data:`ADAPTATION_DAMPING`.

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

Arms whose joints differ (``joint_scaling=True``)
-------------------------------------------------
A 6- or 7-axis arm's wrist has about 1/100 of its shoulder's inertia: over the UR5's workspace
``lambda_min(M) = 0.016 kg m^2`` against a shoulder inertia of 3.7-4.0, so the uniform rule gives
``L2 = 12.7`` on every joint, a bandwidth ``L2 / M_22`` of 3 rad/s for the shoulder that carries
59 N m of gravity.  The rules above are therefore applied in joint coordinates scaled by each
joint's inertia: with ``D_k`` the smallest effective inertia of joint ``k`` over the box,
``1 / (M^-1)_kk`` (the inertia the joint feels with the others free; for a diagonal gain
``K <= c M`` requires ``K_k <= c / (M^-1)_kk``), and ``D^ = D / max D``:

* ``lambda_min``, ``lambda_max`` are those of ``D^^-1/2 M D^^-1/2``, and the gains per joint
  ``L2_k = L2 D^_k`` (``L2`` the uniform rule's value with these eigenvalues), so
  ``lambda_max(M^-1 K_d) h = 2 / m_h`` still holds at the worst sampled pose: the Jury bound of
  every mode, coupled or not, is ``m_h h`` (PD's ``L2`` at 1 ms: for the UR5 96, 229, 42, 39, 41,
  4.7; for the Panda 13, 164, 10, 47, 6.2, 8.3, 2.0 N m s/rad, against 12.7 and 4.2 uniform);
* ``k_joint = D^`` (row ``k`` adapts at the rates times ``D^_k``), ``eta_P = max(eta_P) D^``,
  ``xi = xi min D^``: in the scaled coordinates every row sees the uniform rule's loop, whose
  damping and sampled-limit arguments hold as above; ``phi = 2 (xi / min D^ + max eta_P) / L2``
  keeps the robust terms' gain inside the layer below ``L2_k / 2`` on every joint;
* the networks' inputs are scaled to the reference (:func:`controller.arnn.network_inputs`:
  ``rbf_q_offset = o``, ``rbf_q_range = a``, ``rbf_qd_range = a w``) and ``rbf_width = sqrt(n/3)``,
  so the orbit fills the box the centres span and the basis over ``2n`` inputs keeps the values
  the paper's has over 6 (the largest ``||Xi||^2``, on the centres' diagonal, is then the same
  2.04 for every ``n``);
* ``W_max`` has the floor ``2 max(eta_P) / min ||Xi||`` where a term vanishes over the box (a
  URDF without friction);
* ``state_time_shift = h/2``: the states (weights, filter) follow the law at ``t - h/2``, so the
  held-input step integrates the adaptation about the sample instant (below: without it the arm
  leads the reference by half a step);
* no command filter (``command_filter = 0``), so the learnt ``Mhat alpha1'`` adds ``L1 Mhat`` to
  the velocity gain, and ``L2`` takes the backstepping's rule ``lambda_min (2 / (m_h h) - L1)``.
  Measured (``benchmarks/robot_controllers.py``, the robot scenario, RMS over 2-10 s): with the
  filter (and ``L2`` by the PD rule) the UR5's error is the filter's lag ``2 zeta_f qdd_d /
  (omega_f L1)``, 1.8-2.3e-4 rad on every joint (0.05-0.74 of PD's), and the Panda's joint 7
  has 1.9 times PD's error; without it the UR5's errors are 1.8e-5 to 1.8e-4 rad (0.03-0.09 of
  PD's) and every joint of both arms beats PD.  The price is stability margin: the largest
  stable step of the 1 ms design is 2.8 ms (UR5) and 2.9 ms (Panda) without the filter, 3.2 and
  3.1 ms with it.  (``omega_f`` is capped at ``0.2 / h`` by the runtime's RK4, so at 1 ms the
  filter cannot be made faster.)

What the ARNN's error is made of at a servo rate (measured on the UR5 with the monolithic
reference of the same loop, no payload, the error over 5-10 s fitted as ``z1 = c_1 qd_d +
c_2 qdd_d``).  Inside each step the runtime integrates the states with the measurement held at
``t_k`` and the reference advancing (the held-input rule of :mod:`controller.fmu_spec`); the
adaptation is an integral action on ``z2``, so with ``state_time_shift = 0`` it nulls the
error's average over the step, ``q_d(t_k + h/2) - q(t_k)``, and the arm leads the reference by
half a step: ``c_1 = -h/2`` (fitted ``-5.0e-4`` s at 1 ms, ``-1.2e-4`` s at 0.25 ms), 5.8e-4 rad
RMS on the UR5's fast joints, more than PD's error on its wrists (2-2.5e-4 rad).  The command
filter adds its lag ``c_2 = 2 zeta_f / (omega_f L1)`` (fitted ``1.25e-4`` s^2).  With the shift
``c_1`` falls to a few 1e-6 s, and without the filter ``c_2`` to a few 1e-6 s^2.  PD and the
exact-model backstepping have no integral action, so no half-step lead.  On the paper's arm the
shift changes nothing that matters (RMS over 5-10 s 3.28e-3, 1.52e-3, 5.7e-4 rad with it,
3.20e-3, 1.32e-3, 6.0e-4 without: the disturbance and the friction dominate there), so its
uniform design keeps ``state_time_shift = 0`` and the figures above.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from controller.errors import ParameterError
from controller.parameters import SERVO_VARIANT, TRAJECTORY, ParameterSet

#: The sampled-data margin: the designed loop's own limit is ``margin * h``.
DEFAULT_MARGIN = 2.5
#: Damping of the adaptation loops (rule for k_C, k_G, k_F).
ADAPTATION_DAMPING = 0.5
#: The ARNN's start-up blend-in time (s) (module docstring).
BLEND_TIME = 1.5
#: The adaptation damping of the rule for k_C, k_G, k_F with the blend-in (module docstring).
BLENDED_DAMPING = 0.4
#: Seeded samples of the workspace box (besides its ``2^n`` corners) for an arm of up to three
#: joints: the paper arm's design, unchanged.
SAMPLES = 3000
#: The same for an arm of more joints (:func:`workspace_bounds`, "How many samples").
SAMPLES_PER_JOINT = 4000
#: Points on the diagonal of the scaled box, where the basis norms are largest (:func:`workspace_bounds`).
DIAGONAL_POINTS = 401
#: Margins of the workspace box around the trajectory: positions (rad) and velocities (rad/s).
Q_MARGIN, QD_MARGIN = 0.2, 0.5


@dataclass(frozen=True)
class WorkspaceBounds:
    """Bounds of the arm's model over the workspace box, for the design rules.

    Attributes
    ----------
    lambda_min, lambda_max
        Extreme eigenvalues of ``M(q)`` (kg m^2), or with joint scaling of
        ``D^{-1/2} M(q) D^{-1/2}`` (``D = diag(joint_scale)``).
    M_max, C_max, G_max, F_max
        Largest absolute entry of ``M``, ``C``, ``G``, ``F``.
    Xi_q_min, Xi_C_min
        Smallest norm of ``Xi(q)`` and of ``Xi_C(q, qd)``; ``Xi_F_min`` of ``Xi_F(qd)``.
    Xi_q_max2, Xi_C_max2, Xi_F_max2
        Largest squared norms.
    G_max_joint
        Largest ``|G_k|`` of each joint.
    joint_scale
        The per-joint inertia scale ``D_k`` relative to the largest (module docstring, "Arms whose
        joints differ"); all 1 without joint scaling.
    samples
        Number of points the bounds were taken over (seeded samples plus the box's corners).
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
    joint_scale: tuple[float, ...] = ()
    samples: int = 0
    G_max_joint: tuple[float, ...] = ()


def _basis(s: np.ndarray, centres: np.ndarray, width: float) -> np.ndarray:
    diff = s[:, None, :] - centres[None, :, None]
    return np.exp(-np.sum(diff * diff, axis=2) / (2.0 * width * width))


def _model(arm):
    """The derived model of ``arm``: ``plant.paper_arm()`` for ``None``, a chain or a planar arm derived."""
    import plant

    if arm is None:
        return plant.paper_arm()
    if isinstance(arm, (plant.SerialChain, plant.Manipulator)):
        return plant.derive_model(arm)
    if all(hasattr(arm, f) for f in ("M", "C", "G", "F")):
        return arm
    raise ParameterError(f"servo design: arm {arm!r} is not a plant.SerialChain, a plant.Manipulator or a "
                         "derived model (plant.derive_model(...), plant.paper_arm())")


def _limits(model, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position limits (lower, upper) and velocity limits of the arm's joints (infinite where none)."""
    chain = getattr(model, "manipulator", None)
    if hasattr(chain, "position_limits") and hasattr(chain, "velocity_limits"):
        lo, hi = chain.position_limits
        return np.asarray(lo, float), np.asarray(hi, float), np.asarray(chain.velocity_limits, float)
    inf = np.full(n, np.inf)
    return -inf, inf, inf


def workspace_bounds(arm, params: ParameterSet, samples: int | None = None, seed: int = 0,
                     joint_scaling: bool = False) -> WorkspaceBounds:
    """The model bounds over the box ``|q_i - o_i| <= a_i + 0.2``, ``|qd_i| <= a_i w_i + 0.5``.

    ``o, a, w`` are the reference's offset, amplitude and frequency (the parameters of
    ``params``); the box is cut to the arm's joint position and velocity limits (a
    :class:`plant.SerialChain` has them; the planar arms have none) and sampled at ``samples``
    seeded points plus its ``2^n`` corners.  ``arm`` is a :class:`plant.SymbolicModel` (a
    :class:`plant.SpatialModel` for a spatial chain), or a chain or planar arm, derived here.
    The bases are those of ``params``: with the servo variant's ``rbf_q_offset``,
    ``rbf_q_range``, ``rbf_qd_range`` (:func:`controller.arnn.network_inputs`) of the scaled inputs.

    How many samples.  The bounds are extremes over the box (the smallest eigenvalue of ``M``,
    the largest entries of ``C`` and ``G``, the smallest basis norms), and an extreme found by
    sampling is approached from inside: too few samples make the design optimistic.  Up to three
    joints ``samples = 3000`` (:data:`SAMPLES`, the paper arm's design); beyond,
    ``4000 n`` (:data:`SAMPLES_PER_JOINT`: 24,000 for the UR5, 28,000 for the Panda, 1 s and 3 s
    of evaluation).  Measured on the UR5 and the Panda scenarios, three seeds against 32,000 n
    samples: at 4000 n the eigenvalue bounds, which set the gains, are within 2.5 % (the
    margin ``m_h = 2.5`` absorbs that), the largest entry of ``C`` within 7 % (it sets only
    ``W_max_C``, a bound with a factor 2 to spare), the joint scales ``D`` within 5 %; the basis
    norms are exact, since their extremes lie at the box's corners (the smallest) and on the
    diagonal of the scaled box (the largest), and both are among the points.  The samples stay
    within the joint limits (the box is cut to them), since the arm never leaves them.

    Parameters
    ----------
    arm
        The model (or the arm it is derived from).
    params
        Its controller's parameter set: the trajectory and the basis.
    samples
        Seeded samples besides the corners; default :data:`SAMPLES` up to three joints,
        :data:`SAMPLES_PER_JOINT` times ``n`` beyond.
    seed
        Seed of the samples.
    joint_scaling
        Also find the per-joint inertia scale ``D`` (module docstring, "Arms whose joints
        differ") and give the eigenvalues of ``D^{-1/2} M D^{-1/2}``.
    """
    model = _model(arm)
    n = params.n
    if samples is None:
        samples = SAMPLES if n <= 3 else SAMPLES_PER_JOINT * n
    qs, qds = _box_points(model, params, samples, seed)
    N = len(qs)

    def stacked(fun, *args) -> np.ndarray:
        # one mapped evaluation over all samples (the same function per column, so the same
        # values as N separate calls): N x rows x cols
        out = np.asarray(fun.map(N)(*[a.T for a in args]), float)
        cols = out.shape[1] // N
        return out.reshape(out.shape[0], N, cols).transpose(1, 0, 2)

    M = stacked(model.M, qs)
    M = 0.5 * (M + M.transpose(0, 2, 1))
    lam_lo, lam_hi, scale = _inertia_bounds(M, n, joint_scaling)
    M_max = float(np.max(np.abs(M)))
    C_max = float(np.max(np.abs(stacked(model.C, qs, qds))))
    G_joint = np.max(np.abs(stacked(model.G, qs)), axis=(0, 2))
    G_max = float(np.max(G_joint))
    F_max = float(np.max(np.abs(stacked(model.F, qds))))
    nq, nC, nF = _basis_norms(params, qs, qds)
    return WorkspaceBounds(lam_lo, lam_hi, M_max, C_max, G_max, F_max,
                           float(nq.min()), float(nC.min()), float(nF.min()),
                           float(np.max(nq) ** 2), float(np.max(nC) ** 2), float(np.max(nF) ** 2),
                           tuple(float(x) for x in scale), N, tuple(float(x) for x in G_joint))


def _box_points(model, params: ParameterSet, samples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``(q, qd)`` rows of :func:`workspace_bounds`' points: ``samples`` seeded points and the
    ``2^n`` corners of the box cut to the joint limits, and, for the scaled inputs, the scaled
    box's diagonal."""
    n = params.n
    o, a, w = params["traj_offset"], params["traj_amplitude"], params["traj_omega"]
    q_half = np.abs(a) + Q_MARGIN
    qd_half = np.abs(a * w) + QD_MARGIN
    lo, hi, v_max = _limits(model, n)
    rng = np.random.default_rng(seed)
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * n)).reshape(n, -1).T
    unit = np.vstack([rng.uniform(-1, 1, (samples, n)), corners])
    qs = np.clip(o + unit * q_half, lo, hi)
    qds = rng.uniform(-1, 1, (len(qs), n)) * qd_half
    qds[-len(corners):] = corners * qd_half
    qds = np.clip(qds, -v_max, v_max)
    if _scaled_inputs(params):
        # the largest basis norms lie on the diagonal s_q = s_qd = t 1 of the scaled box (the
        # centres' line), which random points in 2n dimensions all but miss: add that line
        t_line = np.linspace(-1.0, 1.0, DIAGONAL_POINTS)[:, None]
        qs = np.vstack([qs, np.clip(params["rbf_q_offset"] + t_line * params["rbf_q_range"], lo, hi)])
        qds = np.vstack([qds, np.clip(t_line * params["rbf_qd_range"], -v_max, v_max)])
    return qs, qds


def _scaled_inputs(params: ParameterSet) -> bool:
    """Whether ``params`` has the servo variant's scaled network inputs."""
    return "rbf_qd_range" in {name for name, _ in params.values}


def _inertia_bounds(M: np.ndarray, n: int, joint_scaling: bool) -> tuple[float, float, np.ndarray]:
    """``(lambda_min, lambda_max, D^)`` over the sampled inertia matrices ``M`` (``N x n x n``):
    of ``M`` itself, or with ``joint_scaling`` of ``D^^-1/2 M D^^-1/2`` (module docstring)."""
    scale = np.ones(n)
    if joint_scaling:
        # D_k: the smallest effective inertia 1 / (M^-1)_kk of joint k, relative to the largest
        effective = 1.0 / np.einsum("nkk->nk", np.linalg.inv(M))
        D = effective.min(axis=0)
        scale = D / D.max()
        root = np.sqrt(scale)
        M_scaled = M / (root[:, None] * root[None, :])
        ev = np.linalg.eigvalsh(M_scaled)
    else:
        ev = np.linalg.eigvalsh(M)
    return float(ev[:, 0].min()), float(ev[:, -1].max()), scale


def _basis_norms(params: ParameterSet, qs: np.ndarray, qds: np.ndarray):
    """The basis norms ``||Xi||`` of the ``G``/``M``, ``C`` and ``F`` networks at every point."""
    c, d = params["rbf_centre"], float(params["rbf_width"][0])
    scaled = _scaled_inputs(params)
    s_q = (qs - params["rbf_q_offset"]) / params["rbf_q_range"] if scaled else qs
    s_qd = qds / params["rbf_qd_range"] if scaled else qds
    Xq = _basis(s_q, c, d)
    XC = _basis(np.hstack([s_q, s_qd]), c, d)
    XF = _basis(s_qd, c, d)
    return (np.sqrt(np.sum(X * X, axis=1)) for X in (Xq, XC, XF))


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
            "the arm declares no torque limits (Manipulator.tau_max is None, or a joint of the chain has "
            "no effort limit): pass tau_max=..."
        )
    return np.asarray(lim, dtype=float)


def _trajectory(trajectory: Mapping[str, object] | None) -> dict[str, object]:
    if trajectory is None:
        return {}
    known = {d.name for d in TRAJECTORY}
    unknown = sorted(set(trajectory) - known)
    if unknown:
        raise ParameterError(f"servo design: trajectory has unknown entries {unknown}; give {sorted(known)}")
    return dict(trajectory)


def servo_parameters(h: float, tau_max: float | Sequence[float] | None = None, arm=None,
                     controller: str = "ARNNController", margin: float = DEFAULT_MARGIN,
                     n: int | None = None, m: int = 5, trajectory: Mapping[str, object] | None = None,
                     joint_scaling: bool = False) -> dict[str, float | tuple[float, ...]]:
    """The parameter changes of the servo-rate design of ``controller`` for period ``h`` (module docstring).

    Parameters
    ----------
    h
        Sampling (communication) period, s.
    tau_max
        Per-joint torque limits (N.m); default the arm's ``tau_max``
        (``plant.paper.PAPER_TORQUE_LIMITS`` for the paper's arm, the URDF's effort limits for a
        chain).
    arm
        The arm the bounds come from: a :class:`plant.SymbolicModel` (default
        ``plant.paper_arm()``), a :class:`plant.SerialChain` (``plant.robot("ur5")``) or a
        planar :class:`plant.Manipulator`, derived here; only bounds of its ``M, C, G, F`` and
        its joint limits are used.
    controller
        ``"ARNNController"``, ``"PDController"`` or ``"BacksteppingController"`` (or their servo
        variants, :data:`controller.parameters.SERVO_VARIANT`).
    margin
        ``m_h > 1``: the designed PD part's own sampled limit is ``m_h h``.
    n, m
        Joints (default: the arm's) and RBF nodes.
    trajectory
        The reference the loop tracks, ``{"traj_offset": ..., "traj_amplitude": ...,
        "traj_omega": ..., "traj_phase": ...}`` (any of them; per joint, as
        :class:`~controller.parameters.ParameterSet` takes them), for instance
        :func:`controller.trajectory.within_limits`; default the controller's (the paper's).
        The workspace box is laid around it, and it is part of the returned changes.
    joint_scaling
        The design of an arm whose joints differ by orders of magnitude (module docstring,
        "Arms whose joints differ"): per-joint gains and rates, the networks' inputs scaled to
        the trajectory.  Default ``False``: the paper arm's design, one gain for every joint.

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
    design = _design(h, tau_max, arm, controller, margin, n, m, _trajectory(trajectory), joint_scaling)
    return {k: (tuple(float(x) for x in v) if isinstance(v, (tuple, list, np.ndarray)) else float(v))
            for k, v in design.items()}


def _design(h, tau_max, arm, controller, margin, n, m, traj, joint_scaling) -> dict:
    model = _model(arm)
    if n is None:
        n = model.n
    elif n != model.n:
        raise ParameterError(f"servo design: n = {n} joints, but the arm {model.name!r} has {model.n}; "
                             "leave n out to take the arm's")
    lim = _check(h, margin, tau_max, n)
    if lim is None:
        lim = _arm_limits(model)
    controller = {v: k for k, v in SERVO_VARIANT.items()}.get(controller, controller)
    if controller not in SERVO_VARIANT:
        raise ParameterError(f"servo_parameters: no servo design for {controller!r}; use ARNNController, "
                             "PDController or BacksteppingController (or their servo variants)")
    base = ParameterSet.default("ARNNController", n, m).replace(**traj)
    network: dict[str, object] = {}
    if joint_scaling:
        network = _network_scaling(base)
        base = ParameterSet.default("ARNNServoController", n, m).replace(**traj, **network)
    b = workspace_bounds(model, base, joint_scaling=joint_scaling)
    D = np.asarray(b.joint_scale)

    def gains(reference: float):
        return _gains(reference, D, joint_scaling)

    L1 = min(float(np.max(base["L1"])), 2.0 / (margin * h))
    out: dict[str, object] = {"saturation": 1.0, "tau_max": tuple(map(float, lim)), "L1": L1, **traj}
    if controller == "PDController":
        out["L2"] = gains(2.0 * b.lambda_min / (margin * h))
        return out
    if controller == "BacksteppingController":
        L2 = b.lambda_min * (2.0 / (margin * h) - L1)
        if L2 <= 0:
            raise ParameterError(f"h = {h:g} s is too long for the backstepping's L1 = {L1:g}: L1 h >= 2/margin")
        out["L2"] = gains(L2)
        ps = ParameterSet.default(controller, n)
        out.update(_robust(float(ps["xi"][0]), float(np.max(ps["eta_P"])), L2, D, joint_scaling))
        return out
    return _arnn_design(out, model, base, b, L1, h, margin, n, joint_scaling, network)


def _gains(reference: float, D: np.ndarray, joint_scaling: bool):
    """One gain for every joint (the paper's uniform diag), or each joint's share ``reference D^``."""
    return tuple(reference * D) if joint_scaling else reference


def _arnn_design(out: dict, model, base: ParameterSet, b: WorkspaceBounds, L1: float, h: float, margin: float,
                 n: int, joint_scaling: bool, network: Mapping[str, object]) -> dict:
    """The ARNN's rules (module docstring) added to ``out``, the saturation and ``L1`` of
    :func:`_design`: ``L2``, the command filter, the robust terms, the projection, the rates, the
    blend-in (or, ``joint_scaling``, the network scaling, ``k_joint`` and the state time shift)."""
    D = np.asarray(b.joint_scale)

    def gains(reference: float):
        return _gains(reference, D, joint_scaling)

    # the paper arm's design filters the command, so the learnt Mhat alpha1' adds no velocity gain
    # (K_d = L2); the arm design does not (below), and then K_d = L2 + L1 Mhat -> L2 + L1 M
    filtered = not joint_scaling
    L2 = 2.0 * b.lambda_min / (margin * h) if filtered else b.lambda_min * (2.0 / (margin * h) - L1)
    if L2 <= 0:
        raise ParameterError(f"h = {h:g} s is too long for the ARNN's L1 = {L1:g}: L1 h >= 2/margin")
    qd_d_max = float(np.max(np.abs(base["traj_amplitude"] * base["traj_omega"])))
    qdd_d_max = float(np.max(np.abs(base["traj_amplitude"] * base["traj_omega"] ** 2)))
    # the start-up error: the initial state's, or the sag under gravity before the G-network has
    # learnt anything (the PD part alone holds G with L2 z2 = G)
    sag = float(np.max(np.asarray(b.G_max_joint) / np.broadcast_to(gains(L2), (n,))))
    z2_0 = max(_initial_z2(model, base, L1), sag)
    s_M = L1 * z2_0 + qdd_d_max
    # the blend-in (the paper arm's design) leaves the start-up's error out of the networks, which
    # then take the higher rates of BLENDED_DAMPING (module docstring); the joint-scaled design
    # starts its arm on the reference (controller.trajectory.within_limits): nothing to blend,
    # the rates of ADAPTATION_DAMPING
    blend = {} if joint_scaling else startup_blend(model, n)
    damp = L2 * L2 / (4.0 * (BLENDED_DAMPING if blend else ADAPTATION_DAMPING) ** 2 * b.lambda_max)
    eta_floor = float(np.max(base["eta_P"]))
    out.update({
        "L2": gains(L2),
        "command_filter": 1.0 if filtered else 0.0,
        "filter_omega": min(2.5 * L1, 0.2 / h),
        "filter_zeta": 1.0,
        **_robust(float(base["xi"][0]), float(np.max(base["eta_P"])), L2, D, joint_scaling),
        "projection": 1.0,
        "eta_M": 0.0, "eta_C": 0.0, "eta_G": 0.0, "eta_F": 0.0,
        # a term that is 0 over the box (a URDF without friction) still gets a ball, the size of
        # the robust term's largest gain: torques below it are the sign term's to cover
        "W_max_M": 2.0 * max(b.M_max, eta_floor) / b.Xi_q_min,
        "W_max_C": 2.0 * max(b.C_max, eta_floor) / b.Xi_C_min,
        "W_max_G": 2.0 * max(b.G_max, eta_floor) / b.Xi_q_min,
        "W_max_F": 2.0 * max(b.F_max, eta_floor) / b.Xi_F_min,
        "k_M": 2.0 * L2 / (margin * h * b.Xi_q_max2 * s_M * s_M),
        "k_C": damp / (b.Xi_C_max2 * qd_d_max * qd_d_max),
        "k_G": damp / b.Xi_q_max2,
        "k_F": damp / b.Xi_F_max2,
        **blend,
    })
    if joint_scaling:
        out.update(network)
        out["k_joint"] = tuple(D)
        out["state_time_shift"] = 0.5 * h
    return out


def startup_blend(arm, n: int, blend_time: float = BLEND_TIME) -> dict[str, float | tuple[float, ...]]:
    """The ARNN's start-up blend-in (module docstring): ``blend_time`` and the arm's start state
    ``q0, qd0`` as ``q_start, qd_start`` (:func:`controller.trajectory.blended_trajectory`)."""
    man = getattr(arm, "manipulator", None)
    q0 = np.broadcast_to(np.asarray(getattr(man, "q0", 0.0), float), (n,))
    qd0 = np.broadcast_to(np.asarray(getattr(man, "qd0", 0.0), float), (n,))
    return {"blend_time": float(blend_time), "q_start": tuple(map(float, q0)), "qd_start": tuple(map(float, qd0))}


def _robust(xi: float, eta: float, L2: float, D: np.ndarray, joint_scaling: bool) -> dict:
    """The robust term's gains and boundary layer ``phi = 2 (xi + eta) / L2`` (module docstring)."""
    out: dict[str, object] = {"boundary_layer": 2.0 * (xi + eta) / L2}
    if joint_scaling:
        out["eta_P"] = tuple(eta * D)
        out["xi"] = xi * float(np.min(D))
    return out


def _network_scaling(params: ParameterSet) -> dict[str, object]:
    """The ARNN's scaled inputs for the trajectory of ``params`` and the width ``d = sqrt(n / 3)``.

    ``rbf_q_offset = o``, ``rbf_q_range = a`` and ``rbf_qd_range = a w`` per joint (1 where the
    joint does not move: it has no orbit to fill), so the orbit fills ``[-1, 1]`` in every
    coordinate (:func:`controller.arnn.network_inputs`).
    """
    o, a, w = params["traj_offset"], np.abs(params["traj_amplitude"]), params["traj_omega"]
    speed = np.abs(a * w)
    return {"rbf_q_offset": tuple(o), "rbf_q_range": tuple(np.where(a > 0, a, 1.0)),
            "rbf_qd_range": tuple(np.where(speed > 0, speed, 1.0)),
            "rbf_width": math.sqrt(params.n / 3.0)}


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
