"""
The closed loop through the Python API
======================================

Build the plant and ARNN controller FMUs, connect them, co-simulate the paper's loop with the
disturbance ``tau_d = 2 sin t`` (Gauss-Seidel, h = 1e-5 s, the controller's sampling period),
look at the result and save it.  The paper's scenarios run the same loop for 10 s
(``arnn-cosim run``); here it runs for ``T_STOP`` seconds.
"""

import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from controller.fmu_spec import arnn_spec
from cosim import CoSimulation, connect_vectors
from cosim.experiments.metrics import format_table, run_metrics
from fmu_src import build_fmu
from plant.fmu_spec import manipulator_spec

T_STOP = 0.5  # s; the paper's scenarios use 10 s
FMU_DIR = Path(os.environ.get("ARNN_COSIM_FMU_DIR", "build/fmus"))

# %%
# The FMUs
# --------
# :func:`fmu_src.build_fmu <fmu_src.package.build_fmu>` builds an FMU from a model spec, or returns the one already in the
# folder when its spec hash (its GUID) is unchanged.  Any FMI 2.0 Co-Simulation FMUs would do.
plant_fmu = build_fmu(manipulator_spec(), FMU_DIR)
controller_fmu = build_fmu(arnn_spec(), FMU_DIR)

# %%
# The connections
# ---------------
# The plant's ``q``, ``qd`` go to the controller, the controller's ``tau`` to the plant.
# :func:`cosim.connect_vectors <cosim.master.connections.connect_vectors>` writes the vector connections; the text form works too.
connections = connect_vectors("plant", "controller", ("q", "qd"), 3) + [
    "controller.tau[1] -> plant.tau[1]",
    "controller.tau[2] -> plant.tau[2]",
    "controller.tau[3] -> plant.tau[3]",
]

# %%
# Run
# ---
# Parameters are set by FMU variable name; the master checks the connections, names and values
# before anything runs.
with CoSimulation(
    {"plant": plant_fmu, "controller": controller_fmu},
    connections,
    parameters={"plant": {"d_amp[1]": 2.0, "d_amp[2]": 2.0, "d_amp[3]": 2.0}},
) as sim:
    result = sim.run(h=1e-5, t_stop=T_STOP, scheme="gauss-seidel", record_every=100,
                     record=["plant.q[1]", "plant.q[2]", "plant.q[3]",
                             "controller.q_d[1]", "controller.q_d[2]", "controller.q_d[3]",
                             "controller.tau[1]", "controller.tau[2]", "controller.tau[3]"])

# %%
# The result
# ----------
# Signals are keyed ``"instance.variable"``; a run that diverged is the partial result it is,
# with its ``divergence`` saying where and why.
if result.diverged:
    print(result.divergence.describe())
e = np.array([result[f"controller.q_d[{i}]"] - result[f"plant.q[{i}]"] for i in (1, 2, 3)])
assert np.all(np.isfinite(e))
print(f"{len(result)} rows, t = {result.time[0]} .. {result.time[-1]} s; "
      f"|e1(t_stop)| = {abs(e[0, -1]):.3g} {result.units['plant.q[1]']}")
print(format_table(run_metrics(result, "ARNN", 3, transient=T_STOP / 2)))

fig, ax = plt.subplots(figsize=(7, 3.5))
for i in range(3):
    ax.plot(result.time, e[i], label=f"joint {i + 1}")
ax.set(xlabel="t [s]", ylabel="e = q_d - q [rad]", title="ARNN tracking errors")
ax.legend()
fig.tight_layout()

# %%
# Save
# ----
# One ``.npz`` with every signal, a JSON file of metadata (FMU hashes, parameters, h, scheme,
# versions) and one FMPy-style CSV per FMU; every file is written atomically.  (Here into a
# temporary folder; ``result.save("results/example", "arnn_closed_loop")`` keeps them.)
with tempfile.TemporaryDirectory() as folder:
    paths = result.save(folder, "arnn_closed_loop")
    print("saved:", ", ".join(sorted(Path(p).name for p in paths.values())))
