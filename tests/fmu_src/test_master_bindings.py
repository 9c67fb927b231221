"""The master's bindings (cosim.master.fmi2 / fmi3 behind cosim.master.fmi_api) and its Model
Exchange member (cosim.master.model_exchange).

* Each instance captures its own log: two live instances with the same instance name each get
  their own messages (a closure over the instance's log; no table shared by name).
* The FMI 3.0 binding calls FMI 3.0 functions and names them so: an error names fmi3*, never fmi2*.
* A Model Exchange plant in the closed loop (the master integrates it with CVODE, or SciPy)
  against the Co-Simulation plant: the same loop, agreeing to what the friction's switching and
  the RK4 sub-step leave; FMI 2.0 and 3.0 Model Exchange plants give identical runs.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import CosimError, FMUCallError, ParameterError
from cosim.master.connections import connect_vectors
from cosim.master.cosimulation import CoSimulation
from cosim.master.fmu import FMUInstance, load_fmu
from fmi3_harness import built

LOOP = connect_vectors("plant", "controller", ("q", "qd"), 3) + connect_vectors("controller", "plant", ("tau",), 3)
RECORD = [f"plant.{b}[{i}]" for b in ("q", "qd") for i in (1, 2, 3)]


@pytest.mark.parametrize("version", [2, 3])
def test_two_instances_with_one_name_get_their_own_messages(tmp_path_factory, version):
    fmu = load_fmu(built(tmp_path_factory, "PDController", version))
    a, b = FMUInstance(fmu, "controller"), FMUInstance(fmu, "controller")
    try:
        with pytest.raises(ParameterError):
            a.set_parameters({"L1[1]": -1.0})  # refused by the FMU: the message goes to a's log
        assert len(a.log) == 1 and "L1[1]" in a.log[0][2]
        assert len(b.log) == 0
        b.setup_experiment(0.0, None)
        with pytest.raises(FMUCallError):
            b.exit_initialization_mode()  # illegal before enter: b's log only
        assert len(a.log) == 1 and len(b.log) == 1 and "illegal call sequence" in b.log[0][2]
    finally:
        a.free(terminate=False)
        b.free(terminate=False)
        fmu.close()


def test_fmi3_binding_names_fmi3_calls(tmp_path_factory):
    fmu = load_fmu(built(tmp_path_factory, "PDController", 3))
    inst = FMUInstance(fmu, "controller")
    try:
        with pytest.raises(FMUCallError, match="fmi3ExitInitializationMode returned Error") as e:
            inst.exit_initialization_mode()
        assert "fmi2" not in str(e.value)
        assert inst.exchange.get_real.__name__ == "fmi3GetFloat64"
        assert inst.exchange.do_step.__name__ == "fmi3DoStep"
    finally:
        inst.free(terminate=False)
        fmu.close()


def _loop(fmus, model_exchange=None, h=1e-4, t_stop=0.3, stepper="auto"):
    with CoSimulation(fmus, LOOP, model_exchange=model_exchange, stepper=stepper) as sim:
        result = sim.run(h=h, t_stop=t_stop, record=RECORD)
        return result, result.metadata["stepper"]


@pytest.fixture(scope="module")
def pd_fmus(tmp_path_factory):
    return {v: {"plant": built(tmp_path_factory, "ManipulatorPlant", v),
                "controller": built(tmp_path_factory, "PDController", v)} for v in (2, 3)}


def test_model_exchange_plant_in_the_loop_agrees_with_co_simulation(pd_fmus):
    """PD loop, h = 1e-4 s, 0.3 s.  The Model Exchange plant (CVODE, rtol 1e-10) sees the same
    held torque over each step as the Co-Simulation plant, whose RK4 sub-step (1e-5 s here)
    leaves an error of O(dt) at each friction switch (the sign evaluated inside the stages): the
    angles agree to 1e-5 rad, the velocities to 1e-3 rad/s (about dt F_c / M), and shrinking the
    sub-step tenfold brings the Co-Simulation plant closer."""
    me, loop = _loop(pd_fmus[2], {"plant": {"solver": "cvode", "rtol": 1e-10}})
    assert loop == "python" and me.divergence is None
    errors = []
    for dt in (1e-5, 1e-6):
        with CoSimulation(pd_fmus[2], LOOP, {"plant": {"max_internal_step": dt}}) as sim:
            cs = sim.run(h=1e-4, t_stop=0.3, record=RECORD)
        errors.append({n: float(np.max(np.abs(me.signals[n] - cs.signals[n]))) for n in RECORD})
    last = errors[-1]
    assert max(last[n] for n in RECORD[:3]) < 1e-5 and max(last[n] for n in RECORD[3:]) < 1e-3, last
    assert sum(errors[1].values()) < sum(errors[0].values())
    assert np.ptp(me.signals["plant.q[1]"]) > 0.1  # the arm moves


def test_model_exchange_plant_is_the_same_in_both_versions_and_with_scipy(pd_fmus):
    """FMI 2.0 and 3.0 Model Exchange plants give the same run bit for bit (one core); CVODE
    converges to SciPy's DOP853 as its tolerance shrinks.  CVODE's global error is about its
    number of internal steps (a BDF restart at each of the 500 communication points) times
    ``rtol``: some 1e-5 rad/s at 1e-9, some 1e-8 at 1e-12, so at 1e-12 it agrees with DOP853
    (whose own error is far smaller) to 1e-6 of the signal's scale, with a margin of 100, and the
    disagreement shrinks by more than 100 from 1e-9 to 1e-12."""
    fmi2, _ = _loop(pd_fmus[2], {"plant": {"rtol": 1e-9}}, t_stop=0.05)
    fmi3, _ = _loop(pd_fmus[3], {"plant": {"rtol": 1e-9}}, t_stop=0.05)
    for n in RECORD:
        assert np.array_equal(fmi2.signals[n], fmi3.signals[n]), n
    tight, _ = _loop(pd_fmus[2], {"plant": {"rtol": 1e-12}}, t_stop=0.05)
    dop853, _ = _loop(pd_fmus[2], {"plant": {"solver": "scipy", "rtol": 1e-12}}, t_stop=0.05)
    for n in RECORD:
        scale = max(1.0, float(np.max(np.abs(dop853.signals[n]))))
        loose = np.max(np.abs(fmi2.signals[n] - dop853.signals[n]))
        close = np.max(np.abs(tight.signals[n] - dop853.signals[n]))
        assert close <= 1e-6 * scale and close < loose / 100, (n, close, loose)


def test_model_exchange_options_are_checked(pd_fmus):
    with pytest.raises(CosimError, match="solver must be one of"):
        _loop(pd_fmus[2], {"plant": {"solver": "euler"}})
    with pytest.raises(CosimError, match="unknown instances"):
        CoSimulation(pd_fmus[2], LOOP, model_exchange={"plants": {}})
    with pytest.raises(CosimError, match="no Model Exchange interface"):
        _loop(pd_fmus[2], {"controller": {}})
