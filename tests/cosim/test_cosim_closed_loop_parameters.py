"""Every parameter the closed-loop FMU declares does something: the servo ARNN at 1 ms with
trajectory inputs (its design's values) inside, on the paper's arm.

A parameter changes the loop's functions (``der(x)``, the outputs or the initial state, at a
point where every state and input is non-zero), or its description says it is used only with a
switch on, and with that switch on it changes them; the two sub-steps, which only the C of the
control period reads, change the run.  The paper's trajectory's parameters and the start-up
blend-in's are not declared with trajectory inputs (they would be inert).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from controller import fmu_spec
from controller.parameters import ParameterSet
from controller.servo import servo_parameters
from cosim.experiments.experiment import model_spec
from fmu_src.closed_loop import SUB_STEP, closed_loop_spec

H = 1e-3


@pytest.fixture(scope="module")
def spec():
    ps = ParameterSet.default("ARNNServoController").replace(**servo_parameters(H, controller="ARNNServoController"))
    return closed_loop_spec(model_spec("ManipulatorPlant"), fmu_spec.arnn_spec(servo=True, params=ps,
                                                                              trajectory="inputs"))


def _evaluate(spec, p, x, u, t=0.37):
    return np.concatenate([np.asarray(spec.ode(t, x, u, p)).ravel(), np.asarray(spec.output(t, x, u, p)).ravel(),
                           np.asarray(spec.initial_state(p)).ravel()])


def _changed(v, value):
    if v.type == "Boolean":
        return 1.0 - value
    return 1.3 * value + 0.1  # stays above any lower bound >= 0 and moves a zero


#: Parameters whose effect needs another value on: the last link's length places the payload
#: only (the tip arm's link masses sit at their r_c, the payload at the tip, l).
NEEDS_THE_PAYLOAD = ("plant.l[3]",)
#: Those that act only in the C of the control period (tested by running it).
SUB_STEPS = (f"plant.{SUB_STEP}", f"controller.{SUB_STEP}")


def test_no_parameter_of_the_paper_trajectory_or_the_blend_in_with_trajectory_inputs(spec):
    names = {v.name.split("[")[0] for v in spec.parameters}
    paper_only = ("traj_offset", "traj_amplitude", "traj_omega", "traj_phase", "blend_time", "q_start", "qd_start",
                  "state_time_shift")
    assert not {f"controller.{name}" for name in paper_only} & names
    # while the form with the paper's trajectory keeps them
    ps = ParameterSet.default("ARNNServoController")
    assert set(paper_only) <= {v.name.split("[")[0] for v in fmu_spec.arnn_spec(servo=True, params=ps).parameters}


def test_every_declared_parameter_changes_the_loop_or_is_documented_as_used_only_with_a_switch(spec):
    """Three points: the design's values with small states (0.05-0.2) and inputs (0.1-0.4); and
    two active ones, every switch on and a 1.6 kg payload: one with every weight vector at 0.99
    of its W_max (inside the projection's band, so its bound and tolerance act; the saturation
    off there, as a saturated joint does not adapt), one with desired positions of 1-2 rad and
    the command filter off (torques beyond tau_max, so the saturation acts).  A parameter that
    changes nothing at the first point must change something at an active one and be documented
    as used only with that switch on (or be a switch, or need the payload)."""
    rng = np.random.default_rng(7)
    params = list(spec.parameters)
    index = {v.name: i for i, v in enumerate(params)}
    p0 = np.array([float(v.start) for v in params])
    x0 = np.asarray(spec.initial_state(p0)).ravel()
    x_small, u_small = x0 + rng.uniform(0.05, 0.2, len(spec.states)), rng.uniform(0.1, 0.4, len(spec.inputs))
    ordinary = (p0, x_small, u_small)
    p_on = p0.copy()
    for i, v in enumerate(params):
        if v.type == "Boolean":
            p_on[i] = 1.0
    p_on[index["plant.payload"]] = 1.6
    p_unsaturated = p_on.copy()
    p_unsaturated[index["controller.saturation"]] = 0.0
    x_band = x_small.copy()
    vectors: dict[str, list[int]] = {}
    for k, v in enumerate(spec.states):  # controller.W_M[k,j,l]: the vector of (k, j), group M
        if v.name.startswith("controller.W_"):
            vectors.setdefault(v.name.rsplit(",", 1)[0], []).append(k)
    for head, ks in vectors.items():
        bound = p0[index[f"controller.W_max_{head.split('W_')[1].split('[')[0]}"]]
        x_band[ks] *= 0.99 * bound / np.linalg.norm(x_band[ks])
    p_unfiltered = p_on.copy()
    p_unfiltered[index["controller.command_filter"]] = 0.0
    active = ((p_unsaturated, x_band, u_small), (p_unfiltered, x_small, rng.uniform(1.0, 2.0, len(spec.inputs))))
    inert, needed_more = [], []
    for i, v in enumerate(params):
        if v.name in SUB_STEPS:
            continue

        def moves(point):
            p, x, u = point
            q = p.copy()
            q[i] = _changed(v, p[i])
            return not np.array_equal(_evaluate(spec, q, x, u), _evaluate(spec, p, x, u))

        if moves(ordinary):
            continue
        if not any(moves(point) for point in active):
            inert.append(v.name)
            continue
        needed_more.append(v.name)
        documented = (v.type == "Boolean" or v.name in NEEDS_THE_PAYLOAD
                      or re.search(r"used only with \w+ on", v.description or "") is not None)
        assert documented, f"{v.name} acts only with a switch on, but its description does not say so"
    assert inert == [], inert
    # the projection and the saturation were exercised: their switches and bounds needed the active point
    assert {"controller.projection", "controller.saturation", "controller.W_max_C", "controller.tau_max[3]"} <= set(
        needed_more), needed_more


def test_the_two_sub_steps_change_the_run(spec):
    import fmpy

    from tests.shared_fmus import FMU_CACHE, build_test_fmu

    path = build_test_fmu(spec, FMU_CACHE / "servo-design")  # beside the other servo-design FMUs
    desired = {f"{b}[{i}]": 0.1 * i for b in ("q_d", "qd_d") for i in range(1, 4)}
    runs = {}
    for key, changes in (("default", {}), ("plant", {f"plant.{SUB_STEP}": 5e-5}),
                         ("controller", {f"controller.{SUB_STEP}": 2.5e-4})):
        r = fmpy.simulate_fmu(str(path), stop_time=0.05, step_size=H, output_interval=H,
                              start_values={"h_control": H, **desired, **changes}, output=["q[1]", "tau[1]"])
        runs[key] = np.column_stack([r["q[1]"], r["tau[1]"]])
    assert not np.array_equal(runs["plant"], runs["default"])
    assert not np.array_equal(runs["controller"], runs["default"])
