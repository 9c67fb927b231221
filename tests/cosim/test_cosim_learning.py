"""The learning analysis: the true term against an independent recursive Newton-Euler, and the
share and error of a network that is exactly right or learns nothing."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.experiments.learning import learning, true_term
from cosim.results.result import SimulationResult

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "plant"))
from plant_rnea_reference import rnea  # noqa: E402


def result(y_hat_of_f, rng):
    import plant
    from controller.parameters import parameter_values
    from plant.fmu_spec import parameter_values as plant_values

    t = np.arange(0.0, 2.0, 1e-3)
    amp, om = np.array([1.0, 0.5, 1.0]), np.array([1.5, 2.0, 1.5])
    q = amp * np.sin(om * t[:, None]) + 0.01 * rng.standard_normal((len(t), 3))
    qd = amp * om * np.cos(om * t[:, None])
    meta = {"parameters_in_effect": {"plant": plant_values(plant.paper_arm()),
                                     "controller": parameter_values("ARNNController")}}
    arm = plant.paper_manipulator("tip")
    qdd_d = -amp * om**2 * np.sin(om * t[:, None])
    f = np.array([rnea([lk.m for lk in arm.links], [lk.l for lk in arm.links], [lk.r_c for lk in arm.links],
                       [lk.I_c for lk in arm.links], qi, qdi, qddi, arm.g) for qi, qdi, qddi in zip(q, qd, qdd_d)])
    f += np.array(arm.F_c) * np.sign(qd)
    y = y_hat_of_f(f)
    sig = {f"plant.q[{i}]": q[:, i - 1] for i in (1, 2, 3)}
    sig.update({f"plant.qd[{i}]": qd[:, i - 1] for i in (1, 2, 3)})
    sig.update({f"controller.y_hat[{i}]": y[:, i - 1] for i in (1, 2, 3)})
    sig.update({f"controller.tau[{i}]": 2 * f[:, i - 1] for i in (1, 2, 3)})
    return SimulationResult(t, sig, metadata=meta), f


def test_true_term_equals_an_independent_newton_euler(rng):
    res, f = result(lambda f: f, rng)
    np.testing.assert_allclose(true_term(res, 3), f, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("case, share, small_error", [("exact", 0.5, True), ("nothing", 0.0, False)])
def test_share_and_error(case, share, small_error, rng):
    res, f = result((lambda f: f) if case == "exact" else (lambda f: np.zeros_like(f)), rng)
    lc = learning(res, 3)
    np.testing.assert_allclose(lc.share, share, atol=1e-12)  # tau = 2 f in this synthetic run
    assert (np.max(lc.error) < 1e-8) == small_error
    assert learning(SimulationResult(res.time, {"plant.q[1]": res["plant.q[1]"]}), 3) is None
