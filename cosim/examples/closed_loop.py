"""The Python API end to end: build two FMUs, connect them, run, inspect, save.

    .venv/bin/python cosim/examples/closed_loop.py

Builds (or reuses) the plant and ARNN controller FMUs in build/fmus/, runs one
second of the paper's closed loop at h = 1e-5 s (sampled-data control,
Gauss-Seidel), prints the tracking error and saves the result to
results/example/.
"""

from __future__ import annotations

import numpy as np

from controller.fmu_spec import arnn_spec
from cosim import CoSimulation, connect_vectors
from cosim.experiments.metrics import format_table, run_metrics
from fmu_src import build_fmu
from plant.fmu_spec import manipulator_spec


def main() -> None:
    # 1. The FMUs (any FMI 2.0 Co-Simulation FMUs would do).
    plant_fmu = build_fmu(manipulator_spec(), "build/fmus")
    controller_fmu = build_fmu(arnn_spec(), "build/fmus")

    # 2. The connections: plant q, qd -> controller; controller tau -> plant.
    connections = connect_vectors("plant", "controller", ("q", "qd"), 3) + [
        "controller.tau[1] -> plant.tau[1]",  # the text form works too
        "controller.tau[2] -> plant.tau[2]",
        "controller.tau[3] -> plant.tau[3]",
    ]

    # 3. Load, check and configure (parameters by FMU variable name).
    with CoSimulation(
        {"plant": plant_fmu, "controller": controller_fmu},
        connections,
        parameters={"plant": {"d_amp[1]": 2.0, "d_amp[2]": 2.0, "d_amp[3]": 2.0}},
    ) as sim:
        # 4. Run: h is the sampling period of the controller.
        result = sim.run(h=1e-5, t_stop=1.0, scheme="gauss-seidel", record_every=100,
                         record=["plant.q[1]", "plant.q[2]", "plant.q[3]",
                                 "controller.q_d[1]", "controller.q_d[2]", "controller.q_d[3]",
                                 "controller.tau[1]", "controller.tau[2]", "controller.tau[3]"])

    # 5. The result object.
    if result.diverged:
        print(result.divergence.describe())
    e1 = result["controller.q_d[1]"] - result["plant.q[1]"]
    print(f"{len(result)} rows, t = {result.time[0]} .. {result.time[-1]} s; "
          f"|e1(t_stop)| = {abs(e1[-1]):.3g} {result.units['plant.q[1]']}; "
          f"wall time {result.metadata['wall_time_s']:.1f} s")
    print(format_table(run_metrics(result, "ARNN", 3, transient=0.5)))
    paths = result.save("results/example", "arnn_1s")
    print("saved:", ", ".join(str(p) for p in paths.values()))
    assert np.all(np.isfinite(e1))


if __name__ == "__main__":
    main()
