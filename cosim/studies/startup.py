"""How a saturated loop starts: samples at the actuator limits, sign-alternating saturation, tracking after.

:func:`startup_metrics` reads a run recorded at every step (``plant.tau[i]`` or
``controller.tau[i]``, ``controller.q_d[i]``, ``plant.q[i]``) against the actuator limits ``L_i``
(:func:`cosim.studies.verdict.actuator_limits`), per joint:

``at_limit``, ``at_limit_after``
    The steps with ``|tau_i| >= L_i`` (the clip returns ``L_i`` itself: an exact comparison), over
    the run and from ``t_after`` on.
``sign_changes``
    How often two successive steps at the limit (with any number of steps inside the limits
    between them) are at opposite limits, ``+L_i`` then ``-L_i`` or back: 0 means the torque never
    switched from one limit to the other, the chatter at full torque a real joint would feel.
``rms_error``
    The RMS of ``e_i = q_d,i - q_i`` over the window ``[t_a, t_b]``.
``peak_torque``
    ``max |tau_i|`` over the run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class StartupMetrics:
    """One joint's start-up figures (module docstring)."""

    at_limit: int
    at_limit_after: int
    sign_changes: int
    rms_error: float
    peak_torque: float

    def to_json(self) -> dict:
        return asdict(self)


def startup_metrics(result, limits: Sequence[float], t_after: float = 0.2,
                    window: tuple[float, float] = (5.0, 10.0)) -> list[StartupMetrics]:
    """The figures of every joint of ``result`` (module docstring); ``result`` must record every step."""
    t = result.time
    after = t >= t_after - 1e-12
    in_window = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)
    out = []
    for i, limit in enumerate(limits, start=1):
        name = f"plant.tau[{i}]" if f"plant.tau[{i}]" in result else f"controller.tau[{i}]"
        tau = np.asarray(result[name])
        at = np.abs(tau) >= limit
        signs = np.sign(tau[at])
        e = result[f"controller.q_d[{i}]"] - result[f"plant.q[{i}]"]
        out.append(StartupMetrics(int(at.sum()), int(at[after].sum()), int(np.sum(signs[1:] != signs[:-1])),
                                  float(np.sqrt(np.mean(e[in_window] ** 2))) if in_window.any() else float("nan"),
                                  float(np.max(np.abs(tau)))))
    return out
