"""The master on a toy closed loop (mass + PID): exactness against the monolithic reference,
Jacobi's first-order error, divergence, interruption, bad files and bad parameters."""

from __future__ import annotations

import signal
import zipfile

import numpy as np
import pytest

from cosim.errors import ConnectionConfigError, CosimError, FMULoadError, ParameterError
from cosim.master.cosimulation import CoSimulation
from cosim.master.reference import SampledReference
from cosim.results.result import SimulationResult
from tests.cosim.toy_loop import CONNECTIONS, toy_controller, toy_plant

RECORD = ["plant.q[1]", "plant.qd[1]", "plant.qdd[1]", "controller.tau[1]", "controller.z1[1]", "controller.x[1]"]


@pytest.fixture(params=["python", "fast"])
def stepper(request):
    """Both steppers: the Python one and the compiled one (cosim.master.fastloop) must behave the same."""
    if request.param == "fast":
        from cosim.master.fastloop import available

        if not available():
            pytest.skip("the compiled loop cannot be built here (no C compiler?)")
    return request.param


@pytest.fixture
def sim(toy_fmus, stepper):
    with CoSimulation(toy_fmus, CONNECTIONS, stepper=stepper) as s:
        yield s


@pytest.fixture(scope="module")
def reference():
    return SampledReference({"plant": toy_plant(), "controller": toy_controller()}, CONNECTIONS, jit=False)


@pytest.mark.parametrize("h", [1e-3, 2.5e-3])  # one internal RK4 step, and three (max_internal_step = 1e-3)
def test_gauss_seidel_reproduces_the_monolithic_sampled_reference(sim, reference, h):
    res = sim.run(h=h, t_stop=2.0, record=RECORD)
    ref = reference.run(h=h, t_stop=2.0, record=RECORD)
    assert res.complete and len(res) == len(ref) == round(2.0 / h) + 1
    np.testing.assert_array_equal(res.time, ref.time)
    for name in RECORD:
        scale = np.max(np.abs(ref[name]))
        assert np.max(np.abs(res[name] - ref[name])) <= 1e-12 * scale, name


def test_jacobi_reproduces_its_reference_and_differs_from_gauss_seidel_by_order_h(sim, reference):
    errors = []
    for h in (4e-3, 2e-3, 1e-3):
        jac = sim.run(h=h, t_stop=2.0, scheme="jacobi", record=RECORD)
        np.testing.assert_allclose(jac["plant.q[1]"], reference.run(h=h, t_stop=2.0, scheme="jacobi",
                                                                  record=RECORD)["plant.q[1]"], rtol=0, atol=1e-12)
        gs = reference.run(h=h, t_stop=2.0, record=RECORD)
        errors.append(np.max(np.abs(jac["plant.q[1]"] - gs["plant.q[1]"])))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] > 1e-6, "Jacobi must differ from Gauss-Seidel (one step of extra delay)"
    np.testing.assert_allclose(orders, 1.0, atol=0.15)


def test_time_comes_from_integer_step_counts(sim):
    h, every = 1e-3, 9
    res = sim.run(h=h, t_stop=1.0, t0=0.3, record=["plant.q[1]"], record_every=every)
    k = np.r_[np.arange(0, 701, every), 700]  # N = 700 steps; the last point is always recorded
    np.testing.assert_array_equal(res.time, 0.3 + k * h)


def test_metadata_names_fmus_parameters_and_settings(sim, toy_fmus):
    sim.set_parameters({"controller": {"kp": np.float64(30.0), "kd": np.int64(6)}})  # numpy numbers are numbers
    res = sim.run(h=1e-3, t_stop=0.1, record=["plant.q[1]"])
    meta = res.metadata
    assert meta["instances"]["plant"]["sha256"] and meta["instances"]["plant"]["guid"].startswith("{")
    assert meta["parameters"]["controller"] == {"kp": 30.0, "kd": 6}
    assert meta["parameters_in_effect"]["controller"]["kp"] == 30.0
    assert meta["parameters_in_effect"]["plant"]["m"] == 2.0
    assert (meta["h"], meta["scheme"], meta["order"]) == (1e-3, "gauss-seidel", ["plant", "controller"])
    assert meta["versions"]["fmpy"] and meta["wall_time_s"] > 0
    assert meta["stepper"] == sim.stepper.name


def test_unknown_stepper_is_refused(toy_fmus):
    with pytest.raises(CosimError, match=r"stepper must be one of \('auto', 'python', 'fast'\) or a stepping function, not 'c'"):
        CoSimulation(toy_fmus, CONNECTIONS, stepper="c")


def test_divergence_beyond_the_bound_is_reported_and_the_partial_result_is_valid(toy_fmus, tmp_path, stepper):
    with CoSimulation(toy_fmus, CONNECTIONS, {"controller": {"kp": 4000.0}}, stepper=stepper) as s:
        res = s.run(h=0.05, t_stop=100.0, bound=1e6, record=RECORD)
    d = res.divergence
    assert res.diverged and d.reason == "bound" and d.instance in ("plant", "controller")
    assert 0 < d.time < 100.0 and abs(d.value) >= 1e6
    assert f"{d.instance}.{d.variable}" in RECORD or d.variable in ("q[1]", "qd[1]", "tau[1]")
    assert len(res) == d.step and res.time[-1] == pytest.approx(d.time - 0.05)
    assert all(np.all(np.abs(res[n]) < 1e6) for n in RECORD)
    res.save(tmp_path, "diverged")
    back = SimulationResult.load(tmp_path, "diverged")
    assert back.diverged and back.divergence.describe() == d.describe()


def test_non_finite_state_reported_with_the_fmu_log_message(toy_fmus, stepper):
    with CoSimulation(toy_fmus, CONNECTIONS, {"controller": {"kp": 4000.0}}, stepper=stepper) as s:
        res = s.run(h=0.05, t_stop=100.0, bound=float("inf"), record=RECORD)
    d = res.divergence
    assert d.reason == "fmi-status" and d.call == "fmi2DoStep returned Discard"
    assert "non-finite" in d.message and d.instance in d.describe()
    assert all(np.all(np.isfinite(res[n])) for n in RECORD)


def test_ctrl_c_leaves_a_valid_partial_result(sim, tmp_path):
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        res = sim.run(h=1e-4, t_stop=1000.0, record=RECORD, record_every=3)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert res.interrupted and not res.diverged and 2 < len(res) < 1000.0 / 3e-4
    np.testing.assert_array_equal(res.time, (np.arange(len(res)) * 3) * 1e-4)  # t = k h, k = 0, 3, 6, ...
    assert all(np.all(np.isfinite(res[n])) for n in RECORD)
    res.save(tmp_path, "partial")
    assert SimulationResult.load(tmp_path, "partial").interrupted


def test_missing_fmu_file_is_a_clear_error(toy_fmus, tmp_path):
    with pytest.raises(FMULoadError, match=r"nothere.fmu does not exist; build the FMUs with 'arnn-cosim build'"):
        CoSimulation({"plant": tmp_path / "nothere.fmu", "controller": toy_fmus["controller"]}, CONNECTIONS)


def _with_damaged_member(src: Path, dst: Path, damaged: str) -> None:
    """A stored (uncompressed) copy of ``src`` with one byte of member ``damaged`` flipped and its
    recorded CRC left as it was."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as zout:
        for item in zin.infolist():
            zout.writestr(item.filename, zin.read(item), zipfile.ZIP_STORED)
    data = bytearray(dst.read_bytes())
    with zipfile.ZipFile(dst) as z:
        info = z.getinfo(damaged)
    name_len, extra_len = int.from_bytes(data[info.header_offset + 26:info.header_offset + 28], "little"), \
        int.from_bytes(data[info.header_offset + 28:info.header_offset + 30], "little")
    data[info.header_offset + 30 + name_len + extra_len + info.file_size // 2] ^= 0xFF
    dst.write_bytes(bytes(data))


def test_a_damaged_member_the_master_uses_is_named_one_it_does_not_use_is_not_extracted(toy_fmus, tmp_path):
    """The binary's CRC is checked as it is extracted (the error names it); the sources and the
    other platforms' binaries are not extracted, so damage there does not stop a run.

    The other platform's binary is a member added here (``binaries/darwin64``), so the test does
    not depend on the win64 cross compiler that puts ``binaries/win64`` into the FMUs."""
    from cosim.master.fmu import load_fmu

    with zipfile.ZipFile(toy_fmus["plant"]) as z:
        names = z.namelist()
    (so,) = [n for n in names if n.startswith("binaries/linux64/")]
    (source,) = [n for n in names if n.startswith("sources/") and n.endswith("_casadi.c")]
    bad_binary = tmp_path / "badso.fmu"
    _with_damaged_member(toy_fmus["plant"], bad_binary, so)
    with pytest.raises(FMULoadError, match=f"badso.fmu is corrupted: member '{so}' fails its CRC check; rebuild it"):
        load_fmu(bad_binary)
    bad_source = tmp_path / "badsource.fmu"
    _with_damaged_member(toy_fmus["plant"], bad_source, source)
    other = "binaries/darwin64/" + so.rsplit("/", 1)[1].rsplit(".", 1)[0] + ".dylib"
    with zipfile.ZipFile(bad_source, "a") as z:  # appended: the damaged member's offset is kept
        z.writestr(other, b"not a binary for this platform")
    f = load_fmu(bad_source)
    try:
        extracted = {p.relative_to(f.unzipdir).as_posix() for p in f.unzipdir.rglob("*") if p.is_file()}
        assert "modelDescription.xml" in extracted and so in extracted
        assert not any(n.startswith(("sources/", "binaries/win64/", "binaries/darwin64/")) for n in extracted)
        with CoSimulation({"plant": bad_source, "controller": toy_fmus["controller"]}, CONNECTIONS) as sim:
            assert sim.run(h=1e-3, t_stop=0.01).complete
    finally:
        f.close()


def test_the_other_platforms_binaries_are_not_extracted(toy_fmus):
    from cosim.master.fmu import load_fmu

    with zipfile.ZipFile(toy_fmus["plant"]) as z:
        win64 = [n for n in z.namelist() if n.startswith("binaries/win64/")]
    if not win64:
        pytest.skip("the test FMUs have no binaries/win64 (x86_64-w64-mingw32-gcc is not installed: "
                    "apt-get install gcc-mingw-w64-x86-64)")
    f = load_fmu(toy_fmus["plant"])
    try:
        assert not any((f.unzipdir / n).exists() for n in win64)
    finally:
        f.close()


def test_corrupted_fmu_files_are_clear_errors(toy_fmus, tmp_path):
    data = toy_fmus["plant"].read_bytes()
    truncated = tmp_path / "truncated.fmu"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(FMULoadError, match="not a zip archive|corrupted"):
        CoSimulation({"plant": truncated, "controller": toy_fmus["controller"]}, CONNECTIONS)
    garbage = tmp_path / "garbage.fmu"
    garbage.write_bytes(b"this is not an FMU")
    with pytest.raises(FMULoadError, match="garbage.fmu is not an FMU: it is not a zip archive"):
        CoSimulation({"plant": garbage, "controller": toy_fmus["controller"]}, CONNECTIONS)
    no_md = tmp_path / "nomd.fmu"
    with zipfile.ZipFile(toy_fmus["plant"]) as src, zipfile.ZipFile(no_md, "w") as dst:
        for item in src.infolist():
            if item.filename != "modelDescription.xml":
                dst.writestr(item, src.read(item))
    with pytest.raises(FMULoadError, match="has no modelDescription.xml"):
        CoSimulation({"plant": no_md, "controller": toy_fmus["controller"]}, CONNECTIONS)
    bad_xml = tmp_path / "badxml.fmu"
    with zipfile.ZipFile(toy_fmus["plant"]) as src, zipfile.ZipFile(bad_xml, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, b"<fmiModelDescription" if item.filename == "modelDescription.xml" else src.read(item))
    with pytest.raises(FMULoadError, match="modelDescription.xml cannot be read"):
        CoSimulation({"plant": bad_xml, "controller": toy_fmus["controller"]}, CONNECTIONS)
    no_binary = tmp_path / "nobinary.fmu"
    with zipfile.ZipFile(toy_fmus["plant"]) as src, zipfile.ZipFile(no_binary, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    with CoSimulation({"plant": no_binary, "controller": toy_fmus["controller"]}, CONNECTIONS) as s:
        with pytest.raises(FMULoadError, match="shared library for this platform cannot be loaded"):
            s.run(h=1e-3, t_stop=0.01)


def test_bad_connections_are_refused_before_anything_runs(toy_fmus):
    with pytest.raises(ConnectionConfigError, match=r"input plant.tau\[1\] is not connected"):
        CoSimulation(toy_fmus, CONNECTIONS[:2])
    with pytest.raises(ConnectionConfigError, match=r"unknown variable of controller 'q\[2\]'"):
        CoSimulation(toy_fmus, CONNECTIONS + ["plant.q[1] -> controller.q[2]"])


def test_bad_parameters_are_refused_with_their_message(toy_fmus, sim):
    with pytest.raises(ParameterError, match=r"plant: no variable 'mass'"):
        CoSimulation(toy_fmus, CONNECTIONS, {"plant": {"mass": 1.0}})
    with pytest.raises(ParameterError, match=r"variable of causality 'input', not a parameter: 'tau\[1\]'"):
        sim.set_parameters({"plant": {"tau[1]": 1.0}})
    with pytest.raises(ParameterError, match="unknown FMU instance 'plnt'"):
        sim.set_parameters({"plnt": {"m": 1.0}})
    sim.set_parameters({"plant": {"m": -1.0}})  # the FMU itself refuses it, with its own words
    with pytest.raises(ParameterError, match=r"refused the parameter values m=-1.0.*the value must be > 0"):
        sim.run(h=1e-3, t_stop=0.01)


def test_bad_run_settings_are_refused(sim):
    with pytest.raises(CosimError, match="scheme must be one of"):
        sim.run(h=1e-3, t_stop=1.0, scheme="gauss")
    with pytest.raises(CosimError, match="not an integer multiple of h"):
        sim.run(h=3e-3, t_stop=1.0)
    with pytest.raises(ConnectionConfigError, match=r"record: plant has no variable 'q\[9\]'"):
        sim.run(h=1e-3, t_stop=1.0, record=["plant.q[9]"])


def test_debug_logging_turns_on_the_fmus_call_traces(toy_fmus):
    """``debug_logging=True`` asks for every category (loggingOn alone gives only warnings here)."""
    from cosim.master.fmu import FMUInstance, load_fmu

    categories = {}
    for debug in (False, True):
        fmu = load_fmu(toy_fmus["plant"])
        inst = FMUInstance(fmu, "plant", debug_logging=debug)
        inst.setup_experiment(0.0, None)
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
        categories[debug] = {cat for _, cat, _ in inst.log}
        inst.free(terminate=True)
        fmu.close()
    assert "logCalls" in categories[True]
    assert "logCalls" not in categories[False]


def test_reused_instances_give_the_results_of_fresh_ones(paper_fmus):
    """fmi2Reset and a new run on the same instances equals a run on new instances, bit for bit,
    across changed steps and parameters; an error frees them (the next run instantiates)."""
    from cosim.experiments.scenarios import PD_DIST, loop_connections, record_names

    fmus = {"plant": paper_fmus["ManipulatorPlant"], "controller": paper_fmus["PDController"]}
    cases = [dict(h=1e-3, params={"controller": {"L2[1]": 40.0}}), dict(h=5e-4, params={}),
             dict(h=1e-3, params={"plant": {"m[3]": 2.0}})]
    rec = [r for r in record_names(3) if "y_hat" not in r and "tau_smc" not in r]

    def runs(reuse: bool):
        out = []
        with CoSimulation(fmus, loop_connections(), PD_DIST.parameters(), reuse_instances=reuse) as sim:
            for c in cases:
                sim.parameters = {"plant": dict(PD_DIST.parameters()["plant"]), "controller": {}}
                sim.set_parameters(c["params"])
                out.append(sim.run(h=c["h"], t_stop=0.2, record=rec))
                assert bool(sim._kept) == reuse
        return out

    for a, b in zip(runs(False), runs(True)):
        assert all(np.array_equal(a[k], b[k]) for k in a.names)
        assert a.metadata["parameters_in_effect"] == b.metadata["parameters_in_effect"]


def test_instances_are_reused_after_a_divergence_the_master_found_not_after_a_discard(paper_fmus):
    """A run stopped by the master's bound leaves the FMUs fine: they are reset and reused, the
    divergence report is the one of fresh instances, and the next run equals a fresh one bit for
    bit.  A run stopped by an FMU's Discard frees them."""
    from cosim.experiments.scenarios import ARNN_DIST, loop_connections

    fmus = {"plant": paper_fmus["ManipulatorPlant"], "controller": paper_fmus["ARNNController"]}
    rec = ["plant.q[1]", "plant.q[3]", "controller.tau[1]"]

    def runs(reuse: bool):
        out, kept = [], []
        with CoSimulation(fmus, loop_connections(), ARNN_DIST.parameters(), reuse_instances=reuse) as sim:
            for h in (2e-3, 1e-3, 5e-4, 1e-5):
                out.append(sim.run(h=h, t_stop=0.2, record=rec))
                kept.append(bool(sim._kept))
        return out, kept

    fresh, _ = runs(False)
    reused, kept = runs(True)
    assert [r.divergence.reason if r.divergence else None for r in fresh] == ["bound", "fmi-status", "bound", None]
    assert kept == [True, False, True, True]
    for a, b in zip(fresh, reused):
        assert str(a.divergence) == str(b.divergence)
        assert all(np.array_equal(a[k], b[k]) for k in a.names)


def test_two_cosimulations_with_the_same_instance_names_each_keep_their_fmus_log(toy_fmus):
    """A study worker keeps one co-simulation per loop, all with instances "plant" and
    "controller": a divergence of one names its own FMU's message, whichever was instantiated last."""
    diverging = {"controller": {"kp": 4000.0}}
    kw = dict(h=0.05, t_stop=100.0, bound=float("inf"), record=RECORD)
    with CoSimulation(toy_fmus, CONNECTIONS, reuse_instances=True) as first, \
            CoSimulation(toy_fmus, CONNECTIONS, reuse_instances=True) as second:
        assert first.run(h=1e-3, t_stop=0.01).complete  # its instances are kept, reset
        assert second.run(h=1e-3, t_stop=0.01).complete  # new instances of the same names
        first.set_parameters(diverging)
        d = first.run(**kw).divergence
    assert d.call == "fmi2DoStep returned Discard" and "non-finite" in d.message


def test_a_kept_instance_logs_after_a_newer_one_was_freed(toy_fmus):
    """FMPy's logger proxy calls the last logger registered: the master's one logger lives as long
    as the process, so an instance that logs after a newer one was freed does not call freed
    memory (this crashed the interpreter; run in a child process so a regression is a failure)."""
    import subprocess
    import sys

    script = f"""
import gc
from cosim.master.cosimulation import CoSimulation
fmus = {{"plant": {str(toy_fmus["plant"])!r}, "controller": {str(toy_fmus["controller"])!r}}}
conns = {CONNECTIONS!r}
kw = dict(h=0.05, t_stop=100.0, bound=float("inf"), record=["plant.q[1]"])
kept = CoSimulation(fmus, conns, reuse_instances=True)
assert kept.run(h=1e-3, t_stop=0.01).complete
with CoSimulation(fmus, conns, {{"controller": {{"kp": 4000.0}}}}) as newer:
    assert newer.run(**kw).divergence.reason == "fmi-status"  # its instances are freed
gc.collect()
kept.set_parameters({{"controller": {{"kp": 4000.0}}}})
print(kept.run(**kw).divergence.message)
kept.close()
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "non-finite" in done.stdout
