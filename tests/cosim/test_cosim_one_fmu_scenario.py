"""``arnn-cosim run --scenarios one_fmu``: the servo ARNN at 1 ms with the payload step as the
plant's and the controller's FMUs and as their one closed-loop FMU, side by side in one table.

The two runs are one loop (the closed-loop FMU runs the master's Gauss-Seidel period inside), so
every recorded signal is equal bit for bit over the whole 10 s, and so is every metric of the
table (the torque's RMS and total variation to rounding: summed in another order); a parameter
given on the command line reaches both.
"""

from __future__ import annotations

import json

import numpy as np

from cosim.commands import cli
from cosim.experiments.scenarios import ARNN_SERVO_PAYLOAD, ARNN_SERVO_PAYLOAD_ONE_FMU, SCENARIOS, record_names
from cosim.results.result import SimulationResult

TWO, ONE = ARNN_SERVO_PAYLOAD.key, ARNN_SERVO_PAYLOAD_ONE_FMU.key
ARGS = ["run", "--scenarios", "one_fmu", "--no-figures", "--no-progress"]


def _results(out):
    return SimulationResult.load(out / "runs", TWO), SimulationResult.load(out / "runs", ONE)


def test_the_scenario_runs_the_loop_as_two_fmus_and_as_one():
    sc = SCENARIOS["one_fmu"]
    assert [r.key for r in sc.runs] == [TWO, ONE]
    assert sc.runs[0].members() == {"plant": "ManipulatorPlant", "controller": "ARNNServoController"}
    assert sc.runs[1].members() == {"robot": "ARNNServoControllerManipulatorPlantLoop"}
    assert sc.runs[1].connections() == [] and sc.record_every == 1
    assert [(e.instance, e.name) for e in sc.runs[1].events_until(10.0)] == [("robot", "plant.payload")]


def test_one_fmu_equals_two_fmus_in_every_recorded_signal_and_every_metric(fmu_cache, capsys, tmp_path):
    out = tmp_path / "r"
    status = cli.main([*ARGS, "--fmu-dir", str(fmu_cache), "--out", str(out)])
    assert status == 0, capsys.readouterr().err
    two, one = _results(out)
    assert len(two.time) == 10_001  # every communication point of the 10 s at 1 ms
    np.testing.assert_array_equal(one.time, two.time)
    expected = [r for r in record_names() if r in two.signals]
    assert sorted(one.signals) == sorted(expected) == sorted(two.signals)
    for name in expected:
        np.testing.assert_array_equal(one[name], two[name], err_msg=name)
    # the payload step happened in both (the torque of joint 3 rises after 5 s)
    k = np.searchsorted(two.time, 5.0)
    assert np.abs(two["plant.tau[3]"][k + 100:]).mean() > np.abs(two["plant.tau[3]"][k - 1000:k]).mean()
    rows = json.loads((out / "metrics.json").read_text())
    table = next(t for t in rows if t["scenario"] == "one_fmu")["rows"]
    by_run = {}  # by the run's label
    for row in table:
        by_run.setdefault(row["run"], []).append({k: v for k, v in row.items() if k != "run"})
    assert list(by_run) == [ARNN_SERVO_PAYLOAD.label, ARNN_SERVO_PAYLOAD_ONE_FMU.label]
    summed = ("rms_torque_after", "chattering_after")
    for a, b in zip(by_run[ARNN_SERVO_PAYLOAD.label], by_run[ARNN_SERVO_PAYLOAD_ONE_FMU.label]):
        # the one FMU has no connections, so its torque window comes from the recorded samples
        # (all of them) instead of the master's every-step sums: the same 8001 values, summed in
        # another order, so equal to n eps = 8001 * 1.1e-16 < 1e-12 relative (positive terms)
        assert (a.pop("sampled"), b.pop("sampled")) == ("every step", "recorded")
        for key in summed:
            np.testing.assert_allclose(b.pop(key), a.pop(key), rtol=1e-12, atol=0)
        assert a == b  # every other metric (errors, peaks, convergence) exactly


def test_a_parameter_on_the_command_line_reaches_the_one_fmu(fmu_cache, capsys, tmp_path):
    out = tmp_path / "p"
    status = cli.main([*ARGS, "--t-stop", "0.2", "-p", "plant.m[3]=2.0", "-p", "controller.L2=30",
                       "--fmu-dir", str(fmu_cache), "--out", str(out)])
    assert status == 0, capsys.readouterr().err
    two, one = _results(out)
    for name in two.signals:
        np.testing.assert_array_equal(one[name], two[name], err_msg=name)
    applied = one.metadata["parameters_in_effect"]
    assert applied["plant"]["m[3]"] == 2.0 and applied["controller"]["L2[2]"] == 30.0
    assert applied["robot"]["h_control"] == 1e-3
    default = tmp_path / "d"
    assert cli.main([*ARGS, "--t-stop", "0.2", "--fmu-dir", str(fmu_cache), "--out", str(default)]) == 0
    assert not np.array_equal(_results(default)[1]["plant.q[1]"], one["plant.q[1]"])


def test_the_monolithic_reference_of_the_one_fmu_loop_is_its_two_fmu_loops():
    """``reference_for`` of the one-FMU loop runs the two-FMU loop's reference: the same rows of
    q, qd and tau over 20 samples of 1 ms (both are one monolithic CasADi evaluation)."""
    from cosim.experiments.experiment import reference_for

    names = [f"plant.{v}[{i}]" for v in ("q", "qd", "tau") for i in (1, 2, 3)]
    rows = []
    for run in (ARNN_SERVO_PAYLOAD, ARNN_SERVO_PAYLOAD_ONE_FMU):
        r = reference_for(run, jit=False).run(h=1e-3, t_stop=0.02, record=names)
        rows.append(np.column_stack([r[n] for n in names]))
    assert rows[0].shape == (21, 9)
    np.testing.assert_array_equal(rows[1], rows[0])
