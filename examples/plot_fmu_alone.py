"""
One FMU alone in FMPy
=====================

The FMUs are ordinary FMI 2.0 Co-Simulation FMUs: FMPy simulates the plant by itself, here
released from ``q1 = 0.3 rad`` with no torque and no disturbance, so it swings under gravity and
Coulomb friction.
"""

import os
from pathlib import Path

import fmpy
import matplotlib.pyplot as plt

from fmu_src import build_fmu
from plant.fmu_spec import manipulator_spec

FMU_DIR = Path(os.environ.get("ARNN_COSIM_FMU_DIR", "build/fmus"))
plant_fmu = build_fmu(manipulator_spec(), FMU_DIR)

# %%
# ``start_values`` are FMU variable names; inputs (``tau[i]``) stay at 0.
r = fmpy.simulate_fmu(str(plant_fmu), stop_time=1.0, step_size=1e-3,
                      start_values={"d_amp[1]": 0.0, "d_amp[2]": 0.0, "d_amp[3]": 0.0, "q0[1]": 0.3},
                      output=["q[1]", "q[2]", "q[3]", "energy"])
print(r.dtype.names, len(r))

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
for i in (1, 2, 3):
    ax1.plot(r["time"], r[f"q[{i}]"], label=f"q[{i}]")
ax1.set(ylabel="q [rad]")
ax1.legend()
ax2.plot(r["time"], r["energy"])
ax2.set(xlabel="t [s]", ylabel="energy [J]")
fig.tight_layout()
