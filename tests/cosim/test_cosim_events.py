"""Tunable parameters changed by the master during a run: a payload step seen by the plant FMU
at exactly the communication point it was set for."""

from __future__ import annotations

import re

import numpy as np
import pytest

from cosim.errors import ParameterError
from cosim.master.cosimulation import CoSimulation, ParameterEvent

H, T_STOP, T_EVENT, PAYLOAD = 1e-3, 0.2, 0.05, 1.6


def tip_energy_per_kg(q: np.ndarray, qd: np.ndarray, l, g: float) -> np.ndarray:
    """g y + |v|^2 / 2 of the tip of the last link (angles from the downward vertical), per kg."""
    theta = np.cumsum(q, axis=1)
    omega = np.cumsum(qd, axis=1)
    y = -np.sum(l * np.cos(theta), axis=1)
    vx = np.sum(l * np.cos(theta) * omega, axis=1)
    vy = np.sum(l * np.sin(theta) * omega, axis=1)
    return g * y + 0.5 * (vx**2 + vy**2)


def test_payload_step_at_its_communication_point(paper_fmus):
    from cosim.experiments.scenarios import PD_DIST, loop_connections

    record = [f"plant.{b}[{i}]" for b in ("q", "qd") for i in (1, 2, 3)] + ["plant.energy"]
    fmus = {"plant": paper_fmus["ManipulatorPlant"], "controller": paper_fmus["PDController"]}
    with CoSimulation(fmus, loop_connections(), PD_DIST.parameters()) as sim:
        event = ParameterEvent(T_EVENT, "plant", "payload", PAYLOAD)
        res = sim.run(h=H, t_stop=T_STOP, record=record, events=[event])
        plain = sim.run(h=H, t_stop=T_STOP, record=record)
    assert res.metadata["events"] == [{"time": pytest.approx(T_EVENT), "step": 50, "instance": "plant",
                                       "name": "payload", "value": PAYLOAD}]
    q = np.column_stack([res[f"plant.q[{i}]"] for i in (1, 2, 3)])
    qd = np.column_stack([res[f"plant.qd[{i}]"] for i in (1, 2, 3)])
    k = int(np.flatnonzero(np.isclose(res.time, T_EVENT))[0])
    assert k == 50
    # before the event the runs are the same; at t_k the state is still the same (set before the
    # step from t_k), but the energy already includes the payload: m_p (g y_tip + |v_tip|^2 / 2)
    for name in record:
        np.testing.assert_array_equal(res[name][: k], plain[name][: k])
    np.testing.assert_array_equal(q[k], np.column_stack([plain[f"plant.q[{i}]"] for i in (1, 2, 3)])[k])
    params = res.metadata["parameters_in_effect"]["plant"]
    l = np.array([params[f"l[{i}]"] for i in (1, 2, 3)])
    jump = res["plant.energy"][k] - plain["plant.energy"][k]
    assert jump == pytest.approx(PAYLOAD * tip_energy_per_kg(q[k:k + 1], qd[k:k + 1], l, params["g"])[0], rel=1e-12)
    # and the motion after it differs (the arm got heavier)
    assert not np.array_equal(res["plant.q[1]"][k + 5:], plain["plant.q[1]"][k + 5:])


@pytest.mark.parametrize("event, message", [
    (ParameterEvent(0.05, "plant", "m[3]", 3.0), "m[3] is a fixed parameter; only tunable ones"),
    (ParameterEvent(0.0505, "plant", "payload", 1.0), "must be a communication point"),
    (ParameterEvent(0.0, "plant", "payload", 1.0), "must be a communication point t0 + k h after t0"),
    (ParameterEvent(0.05, "arm", "payload", 1.0), "no instance 'arm'"),
    (ParameterEvent(0.05, "plant", "payload", float("nan")), "must be a finite number"),
    (ParameterEvent(0.05, "plant", "payload", -1.0), "payload must be in [0.0, None]"),
    (ParameterEvent(0.05, "plant", "q[1]", 1.0), "has no Real parameter 'q[1]'"),
])
def test_bad_events_are_refused_before_the_run(paper_fmus, event, message):
    from cosim.experiments.scenarios import PD_DIST, loop_connections

    fmus = {"plant": paper_fmus["ManipulatorPlant"], "controller": paper_fmus["PDController"]}
    with CoSimulation(fmus, loop_connections(), PD_DIST.parameters()) as sim:
        with pytest.raises(ParameterError, match=re.escape(message)):
            sim.run(h=H, t_stop=T_STOP, events=[event])
