"""The controller FMUs: the generated C equals the numpy reference, bad input is refused, fmpy accepts them.

The four FMUs are built once per session.  These tests skip (loudly) while
``fmu_src.build_fmu`` does not exist yet.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from controller import fmu_spec
from controller.parameters import ParameterSet
from controller.reference import (
    arnn_reference, backstepping_reference, pd_reference, rbfnn_reference, rk4_held,
)
from controller_test_helpers import arnn_state, as_dict
from tests.shared_fmus import set_by_type

fmpy = pytest.importorskip("fmpy")
import fmpy.validation  # noqa: E402
from ctypes import byref  # noqa: E402

from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
)

IDS = ("ARNNController", "RBFNNController", "BacksteppingController", "PDController")


def _build_fmu():
    try:
        import fmu_src

        return fmu_src.build_fmu
    except (ImportError, AttributeError):
        return None


@pytest.fixture(scope="session")
def arm():
    import plant

    return plant.paper_arm()


@pytest.fixture(scope="session")
def fmus(tmp_path_factory, arm):
    """Model identifier -> built .fmu path (n = 3, default parameters)."""
    build = _build_fmu()
    if build is None:
        pytest.skip("fmu_src.build_fmu does not exist yet: the controller FMU tests cannot run")
    out = tmp_path_factory.mktemp("controller_fmus")
    specs = {
        "ARNNController": fmu_spec.arnn_spec(),
        "RBFNNController": fmu_spec.rbfnn_spec(),
        "BacksteppingController": fmu_spec.backstepping_spec(arm),
        "PDController": fmu_spec.pd_spec(),
        "ARNNServoController": fmu_spec.arnn_spec(servo=True),
    }
    paths = {}
    for identifier, spec in specs.items():
        result = build(spec, out)
        path = Path(result) if result is not None else out / f"{identifier}.fmu"
        assert path.is_file(), f"build_fmu gave no file for {identifier}"
        paths[identifier] = path
    return paths


class Instance:
    """An instantiated, initialised controller FMU with its log messages captured."""

    def __init__(self, path: Path, parameters: dict[str, float] | None = None, init: bool = True):
        self.md = fmpy.read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzipped = fmpy.extract(str(path))
        self.messages: list[str] = []

        def logger(component, instance_name, status, category, message):
            self.messages.append(message.decode("utf-8", "replace"))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        try:  # fmpy's proxy formats the variadic message before it reaches the logger
            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(self._callbacks))
        except ImportError:
            pass
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipped,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName="controller")
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        if parameters:
            self.set(parameters)
        if init:
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()

    def set(self, values: dict[str, float]) -> None:
        set_by_type(self.fmu, self.md, values)

    def get(self, names) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[k] for k in names]))

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - an instance in error state cannot terminate
            pass
        self.fmu.freeInstance()


def _names(base: str, n: int = 3) -> list[str]:
    return [f"{base}[{i}]" for i in range(1, n + 1)]


def _n_sub(h: float, max_step: float) -> int:
    return max(1, math.ceil(h / max_step * (1.0 - 8.0 * np.finfo(float).eps)))


def _compare_run(path, reference, states, signals, ps, rng, steps, h, max_step=None, model=None,
                 restart=False):
    """Drive the FMU and the reference with the same random held inputs; return max relative errors.

    The two compute the same expressions in another operation order (CasADi's common
    subexpressions against numpy's) and with other elementary functions: the FMU calls glibc's
    ``exp``, numpy its own SIMD ``exp`` on CPUs with AVX512F, which differs from glibc's by one ulp
    on about 5 % of the arguments (measured over [-50, 0]); on other CPUs it agrees with glibc
    more often.  So the two sides differ by rounding, a few ulp per evaluation, and what the
    comparison can guarantee is that rounding times how much the law amplifies it over the run.

    ``restart``: every step starts the reference from the FMU's own state (read through
    ``fmi2GetReal``, exactly), so a law that amplifies rounding over a run (a stiff one, see
    :func:`test_arnn_fmu_with_servo_techniques_equals_numpy_reference`) is compared one step at a
    time: the difference is then the rounding of one evaluation and one RK4 step, not its growth.
    The returned ``final_state`` is the reference's last state.
    """
    params = ps.flat()
    if max_step is not None:
        params["max_internal_step"] = max_step
    inst = Instance(path, params)
    P = as_dict(ps)
    n_sub = _n_sub(h, max_step if max_step is not None else fmu_spec.MAX_INTERNAL_STEP)
    ref = (lambda t, x, q, qd, P_: reference(t, x, q, qd, P_, model)) if model else reference
    n = ps.n
    servo = reference is arnn_reference and ps.controller == "ARNNServoController"
    x = arnn_state(np.zeros(len(states) - 3 * n), ps) if servo else np.zeros(len(states))
    amplitude, omega = P["traj_amplitude"], P["traj_omega"]
    out_names = [name for s in signals for name in (_names(s.name, n) if s.size == "joint" else [s.name])]
    worst = {"outputs": 0.0, "states": 0.0, "largest_state": 0.0}
    try:
        for k in range(steps):
            t = k * h
            q_d = amplitude * np.sin(omega * t)
            q = q_d + rng.normal(0.0, 0.1, n)
            qd = rng.normal(0.0, 1.0, n)
            inst.set(dict(zip(_names("q", n) + _names("qd", n), np.r_[q, qd])))
            if restart and states:
                x = inst.get(states)
            y = inst.get(out_names)
            _, sig = ref(t, x, q, qd, P)
            y_ref = np.concatenate([np.atleast_1d(sig[s.name]) for s in signals])
            worst["outputs"] = max(worst["outputs"],
                                   np.max(np.abs(y - y_ref)) / max(np.max(np.abs(y_ref)), 1e-300))
            inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            if states:
                x = rk4_held(ref, t, x, q, qd, P, h, n_sub)
                x_fmu = inst.get(states)
                worst["states"] = max(worst["states"],
                                      np.max(np.abs(x_fmu - x)) / max(np.max(np.abs(x)), 1e-300))
                worst["largest_state"] = max(worst["largest_state"], np.max(np.abs(x)))
        worst["final_state"] = x
    finally:
        inst.close()
    return worst


#: Tolerance of the uninterrupted comparisons below (relative to the largest value): the laws
#: without the projection do not amplify rounding over a run (a perturbation of the weights
#: decays or stays), so the two sides stay within the rounding of the last few evaluations,
#: about 10 ulp.  Measured: at most 2.3e-15 over every comparison here, with numpy's exp and with
#: glibc's exp in the reference alike (so the CPU's exp does not matter); 1e-12 leaves a margin
#: of 400, and a change of the equations shows far above it (a gain changed by 1e-6 moves even a
#: single step by 1e-10 or more, see the servo test below).
RUN_RTOL = 1e-12


def test_arnn_fmu_equals_numpy_reference_over_thousands_of_steps(fmus, rng):
    from controller.arnn import SIGNALS, state_names

    worst = _compare_run(fmus["ARNNController"], arnn_reference, state_names(3), SIGNALS,
                         ParameterSet.default("ARNNController"), rng, steps=2000, h=1e-3)
    assert worst["outputs"] <= RUN_RTOL, worst
    assert worst["states"] <= RUN_RTOL, worst
    assert worst["largest_state"] > 0.1, "the weights hardly moved: the comparison would be weak"


def test_arnn_fmu_substeps_equal_reference_rk4(fmus, rng):
    """max_internal_step = h/3: three RK4 sub-steps per doStep, t advancing, inputs held."""
    from controller.arnn import SIGNALS, state_names

    ps = ParameterSet.default("ARNNController").replace(boundary_layer=0.05, tau_limit=200.0)
    worst = _compare_run(fmus["ARNNController"], arnn_reference, state_names(3), SIGNALS, ps,
                         rng, steps=300, h=3e-3, max_step=1e-3)
    assert worst["outputs"] <= RUN_RTOL and worst["states"] <= RUN_RTOL, worst


#: The servo techniques of the test below: the command filter with saturation and the boundary
#: layer; the smooth projection with small bounds and a fast M-law, so the weights press on the
#: projection's band within the run.
SERVO_CASES = {
    "filter": dict(command_filter=1.0, saturation=1.0, tau_max=(40.0, 15.0, 5.0), boundary_layer=0.05),
    "projection": dict(projection=1.0, W_max_M=0.2, W_max_C=0.3, W_max_G=1.0, W_max_F=0.5, eta_M=0.0,
                       eta_G=0.0, k_M=0.5),
}


@pytest.mark.parametrize("case", list(SERVO_CASES))
def test_arnn_fmu_with_servo_techniques_equals_numpy_reference(fmus, rng, case):
    """The generated C of the command filter, saturation and projection against their numpy equations.

    Compared one step at a time (``_compare_run(restart=True)``).  Why: with the projection
    case's fast M-law (k_M = 0.5, 33 times the servo design's) the projected weight dynamics is
    stiff inside the projection band, where ``f(W)`` grows from 0 to 1 over a band of relative width
    ``epsilon / 2``: at h = 1 ms one RK4 step amplifies a perturbation of its starting state up
    to about 100 times (measured over this run: 97), the cap ``min(f, 1)`` keeps it bounded, and
    over 1000 steps a one-ulp difference grows to 3e-6.  Run uninterrupted, the FMU and numpy
    then differ by 3.4e-6 on an AVX512F CPU, whose numpy ``exp`` differs from glibc's in the last
    bit, and by 1e-14 when the reference takes glibc's ``exp`` instead: that is the amplified
    rounding, not a difference of the equations, and it depends on the CPU.

    What one step can guarantee: both sides evaluate the law and its RK4 step from the same
    state; each result is within ``n eps kappa`` of the exact step, with ``n`` about 100
    roundings on the longest chain (the basis ``exp``, the products with ``alpha1'`` and ``z2``,
    the projection, four stages), ``eps = 2^-53`` and ``kappa`` at most about 100, the step's own
    amplification above: 100 * 1.1e-16 * 100 = 1.1e-12 for each side, so 1e-11 for their
    difference bounds it with a margin of about 4, on any x86-64 CPU (measured here: 1.9e-15).
    An error in the equations changes a step by far more: one gain (k_M, k_G or L2) changed by a
    factor 1 + 1e-6 in the reference alone moves the compared outputs or states by 1e-10 to 7e-6
    in these two cases.
    """
    from controller.arnn import SIGNALS, state_names

    ps = ParameterSet.default("ARNNServoController").replace(**SERVO_CASES[case])
    names = state_names(3, servo=True)
    worst = _compare_run(fmus["ARNNServoController"], arnn_reference, names, SIGNALS, ps,
                         rng, steps=1000, h=1e-3, restart=True)
    assert worst["outputs"] <= 1e-11 and worst["states"] <= 1e-11, worst
    assert worst["largest_state"] > 0.1
    if case == "projection":  # the weights did reach the band the test is about
        x = worst["final_state"]
        rows: dict[str, float] = {}
        for name, value in zip(names, x):
            if name.startswith("W_M["):
                row = name[:name.rindex(",")]
                rows[row] = rows.get(row, 0.0) + value * value
        eps = float(ps["projection_tolerance"][0])
        assert max(rows.values()) ** 0.5 >= 0.2 / math.sqrt(1.0 + eps), rows


def test_rbfnn_fmu_equals_numpy_reference(fmus, rng):
    from controller.rbfnn import SIGNALS, state_names

    worst = _compare_run(fmus["RBFNNController"], rbfnn_reference, state_names(3), SIGNALS,
                         ParameterSet.default("RBFNNController"), rng, steps=1000, h=1e-3)
    assert worst["outputs"] <= RUN_RTOL and worst["states"] <= RUN_RTOL, worst


def test_backstepping_fmu_equals_reference(fmus, rng, arm):
    from controller.backstepping import SIGNALS

    model = {k: (lambda *a, _f=getattr(arm, k): np.asarray(_f(*a)).reshape(_f.size_out(0)))
             for k in "MCGF"}
    worst = _compare_run(fmus["BacksteppingController"], backstepping_reference, (), SIGNALS,
                         ParameterSet.default("BacksteppingController", 3, 1), rng, steps=200,
                         h=1e-3, model=model)
    assert worst["outputs"] <= RUN_RTOL, worst


def test_pd_fmu_equals_reference(fmus, rng):
    from controller.pd import SIGNALS

    worst = _compare_run(fmus["PDController"], pd_reference, (), SIGNALS,
                         ParameterSet.default("PDController", 3, 1).replace(L2=40.0), rng,
                         steps=200, h=1e-3)
    assert worst["outputs"] <= RUN_RTOL, worst


@pytest.mark.parametrize("n", [1, 2])
def test_arnn_fmu_of_other_sizes_equals_reference(tmp_path_factory, rng, n):
    """The packager takes the ARNN for any n: n = 1 (20 weights) and n = 2 (60 weights)."""
    from controller.arnn import SIGNALS, state_names

    build = _build_fmu()
    if build is None:
        pytest.skip("fmu_src.build_fmu does not exist yet")
    path = build(fmu_spec.arnn_spec(n), tmp_path_factory.mktemp(f"arnn_n{n}"))
    worst = _compare_run(path, arnn_reference, state_names(n), SIGNALS,
                         ParameterSet.default("ARNNController", n), rng, steps=300, h=1e-3)
    assert worst["outputs"] <= RUN_RTOL and worst["states"] <= RUN_RTOL, worst


@pytest.mark.parametrize("identifier", IDS)
def test_fmpy_validate_is_clean(fmus, identifier):
    assert fmpy.validation.validate_fmu(str(fmus[identifier])) == []


@pytest.mark.parametrize("identifier", IDS)
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_inputs_are_refused(fmus, identifier, bad):
    inst = Instance(fmus[identifier])
    try:
        with pytest.raises(Exception):
            inst.set({"qd[2]": bad})
        assert any("qd[2]" in m and "finite" in m for m in inst.messages), inst.messages
    finally:
        inst.close()


@pytest.mark.parametrize("name, value, range_text", [
    ("rbf_width", 0.0, "> 0"), ("k_M", -1.0, ">= 0"), ("L1[2]", 0.0, "> 0"), ("eta_P[3]", -0.1, ">= 0"),
    ("tau_limit", -5.0, ">= 0"), ("filter_omega", 0.0, "> 0"), ("filter_omega", float("nan"), "> 0"),
    ("filter_zeta", -1.0, "> 0"), ("tau_max[2]", 0.0, "> 0"), ("tau_max[3]", float("nan"), "> 0"),
    ("W_max_M", 0.0, "> 0"), ("projection_tolerance", 1.5, "in (0, 1]")])
def test_out_of_range_parameters_are_refused_with_a_message(fmus, name, value, range_text):
    inst = Instance(fmus["ARNNServoController"], init=False)
    try:
        with pytest.raises(Exception):
            inst.set({name: value})
            inst.fmu.enterInitializationMode()
            inst.fmu.exitInitializationMode()
        assert any(name in m and f"must be {range_text}" in m for m in inst.messages), inst.messages
    finally:
        inst.close()


@pytest.mark.parametrize("name", ["command_filter", "projection", "saturation"])
def test_the_switches_are_booleans(fmus, name):
    """An on/off switch is an FMI Boolean: fmi2SetReal refuses it and names the Boolean setter."""
    inst = Instance(fmus["ARNNServoController"], init=False)
    try:
        assert next(v.type for v in inst.md.modelVariables if v.name == name) == "Boolean"
        with pytest.raises(Exception):
            inst.fmu.setReal([inst.vr[name]], [1.0])
        assert any(f"Boolean variable {name}" in m and "fmi2SetBoolean" in m for m in inst.messages), inst.messages
    finally:
        inst.close()


@pytest.mark.parametrize("identifier", IDS)
def test_simulates_alone_in_fmpy_with_an_input_table(fmus, identifier):
    """fmpy.simulate_fmu with a held (q, qd) table: finite torques; PD's equals its formula."""
    names = _names("q") + _names("qd")
    q, qd = np.array([0.1, 0.0, -0.1]), np.array([0.2, -0.1, 0.0])
    table = np.array([(0.0, *q, *qd), (0.5, *q, *qd)],
                     dtype=[("time", float)] + [(name, float) for name in names])
    result = fmpy.simulate_fmu(str(fmus[identifier]), start_time=0.0, stop_time=0.5,
                               step_size=1e-3, output_interval=1e-3, input=table,
                               output=_names("tau"))
    tau = np.column_stack([result[name] for name in _names("tau")])
    assert tau.shape[0] >= 400 and np.all(np.isfinite(tau))
    if identifier == "PDController":
        P = as_dict(ParameterSet.default("PDController", 3, 1))
        expected = np.array([pd_reference(t, np.zeros(0), q, qd, P)[1]["tau"] for t in result["time"]])
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-9)


def test_directional_derivative_of_tau_matches_finite_differences(fmus, rng):
    """d tau / d (q, qd) from the FMU (generated Jacobian) against central differences of the reference."""
    ps = ParameterSet.default("ARNNController")
    P = as_dict(ps)
    inst = Instance(fmus["ARNNController"], ps.flat())
    try:
        q, qd = np.array([0.3, -0.2, 0.1]), np.array([0.5, 0.4, -0.3])
        # grow some weights first, so y_hat contributes to the derivative
        for k in range(20):
            inst.set(dict(zip(_names("q") + _names("qd"), np.r_[q, qd])))
            inst.fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
        from controller.arnn import state_names

        t = 20 * 1e-3
        x = inst.get(state_names(3))
        assert np.max(np.abs(x)) > 1e-2
        inst.set(dict(zip(_names("q") + _names("qd"), np.r_[q, qd])))
        unknown = [inst.vr[name] for name in _names("tau")]
        direction = rng.normal(size=6)
        known = [inst.vr[name] for name in _names("q") + _names("qd")]
        dtau = np.array(inst.fmu.getDirectionalDerivative(unknown, known, list(direction)))
        eps = 1e-6
        plus = arnn_reference(t, x, q + eps * direction[:3], qd + eps * direction[3:], P)[1]["tau"]
        minus = arnn_reference(t, x, q - eps * direction[:3], qd - eps * direction[3:], P)[1]["tau"]
        np.testing.assert_allclose(dtau, (plus - minus) / (2 * eps), rtol=1e-6, atol=1e-6)
    finally:
        inst.close()


@pytest.mark.parametrize("identifier", ["ARNNController", "BacksteppingController", "RBFNNController"])
def test_zero_tracking_error_gives_finite_output_and_zero_robust_term(fmus, identifier):
    """At t = 0, q = q_d(0) = 0 and qd = q_d'(0): z1 = z2 = 0, where z2/||z2|| is taken as 0 (37)."""
    inst = Instance(fmus[identifier])
    try:
        inst.set(dict(zip(_names("q") + _names("qd"), [0.0, 0.0, 0.0, 1.5, 1.0, 1.5])))
        z2, tau_smc, tau = inst.get(_names("z2")), inst.get(_names("tau_smc")), inst.get(_names("tau"))
        assert np.all(z2 == 0.0) and np.all(tau_smc == 0.0) and np.all(np.isfinite(tau))
        if identifier == "ARNNController":
            assert np.all(tau == 0.0)       # zero weights, zero errors: nothing to apply
        inst.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert np.all(np.isfinite(inst.get(_names("tau"))))
    finally:
        inst.close()
