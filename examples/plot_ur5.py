"""
A UR5 from its URDF file, under the servo ARNN and re-tuned PD
==============================================================

The UR5's URDF file (from the ``example-robot-data`` package) becomes a plant FMU of six joints;
the servo-rate designs of the ARNN and of PD for h = 1 ms, with the file's effort limits as the
actuator limits, become its controller FMUs; the master couples each with the plant and the arm
tracks a smooth reference inside its joint limits (``arnn-cosim run --robot ur5`` runs the same
scenario for 10 s, with a 2 kg payload step at 5 s and the exact-model backstepping beside them).
Here it runs for ``T_STOP`` seconds.  Building the servo ARNN's FMU for six joints takes one to
two minutes of gcc once; the FMUs are reused from ``<FMU_DIR>/ur5/`` afterwards.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import plant
from cosim.commands.robot import build
from cosim.experiments import robot_scenario
from cosim.experiments.experiment import run_cosim
from plant.robots import urdf_path

T_STOP = 1.0  # s; the robot scenario runs 10 s
FMU_DIR = Path(os.environ.get("ARNN_COSIM_FMU_DIR", "build/fmus"))

# %%
# The arm from its URDF file: six revolute joints, the tool frame at the flange ``tool0``.
ur5 = plant.from_urdf(urdf_path("ur5"), tool="tool0", name="ur5")
print(f"{ur5.n} joints, effort limits {ur5.tau_max} N m")

# %%
# The scenario's designs for h = 1 ms and its FMUs (plant ``ManipulatorPlant_ur5``).
sc = robot_scenario.tracking(ur5, 1e-3, T_STOP, ("ARNNServoController", "PDServoController"))
scenario = robot_scenario.scenario(sc)
fmus = build(robot_scenario.specs(sc), robot_scenario.fmu_folder(FMU_DIR, ur5))

# %%
# Each loop co-simulated at 1 ms: the tracking error of every joint, and the torques against
# the effort limits.
results = {loop.label: run_cosim(loop, scenario, fmus, progress=False) for loop in scenario.runs}
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
for (label, res), style in zip(results.items(), ("-", "--")):
    t = np.asarray(res.time)
    e = np.column_stack([res[f"controller.z1[{i}]"] for i in range(1, ur5.n + 1)])
    tau = np.column_stack([res[f"controller.tau[{i}]"] for i in range(1, ur5.n + 1)])
    for i in range(ur5.n):
        axes[0].plot(t, e[:, i], style, color=f"C{i}", label=f"{label}, joint {i + 1}" if style == "-" else None)
        axes[1].plot(t, tau[:, i] / ur5.tau_max[i], style, color=f"C{i}")
    late = t >= T_STOP / 2
    print(f"{label}: max |e| over t >= {T_STOP / 2:g} s = {np.max(np.abs(e[late])):.2e} rad, "
          f"largest |tau| / tau_max = {np.max(np.abs(tau) / np.asarray(ur5.tau_max)):.2f}")
axes[0].set(ylabel="e = q_d - q [rad]", title="UR5: ARNN servo design (solid), PD re-tuned (dashed)")
axes[0].legend(fontsize=7, ncol=3)
axes[1].set(xlabel="t [s]", ylabel="tau / tau_max")
fig.tight_layout()
