"""
Change a gain and rerun a scenario
==================================

The parameter vocabulary of ``arnn-cosim run -p`` works from Python too: here the paper's
Figure 4 scenario (ARNN against RBFNN [3]) runs with the paper's ``L2 = 60`` and with the second
printed value ``L2 = 40`` on every joint, and the tracking errors of the two ARNN runs are compared.
The paper's scenario runs for 10 s; here it runs for ``T_STOP`` seconds.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from cosim.experiments.experiment import run_scenarios

T_STOP = 0.5  # s
FMU_DIR = os.environ.get("ARNN_COSIM_FMU_DIR", "build/fmus")


def quiet(*args, **kwargs):
    """Swallow the progress lines."""


# %%
# The vocabulary: ``instance.name=value``.  ``controller.L2=40`` sets every joint's ``L2[i]``;
# ``controller.L2=40,60,60`` sets each joint in order; ``arnn.k_M=10`` only the ARNN runs;
# ``plant.m[3]=3.2`` one plant parameter.  ``out=None`` writes no files.
nominal = run_scenarios(["fig4"], out=None, fmu_dir=FMU_DIR, t_stop=T_STOP, log=quiet)
lower = run_scenarios(["fig4"], out=None, fmu_dir=FMU_DIR, t_stop=T_STOP, log=quiet,
                      parameters=["controller.L2=40"])
print(lower.table())

# %%
# Each result records the parameter values in effect.
print(sorted(lower.results))
arnn = lower.results["arnn_dist"]
print({k: v for k, v in arnn.metadata["parameters"]["controller"].items() if k.startswith("L2")})

# %%
fig, ax = plt.subplots(figsize=(7, 3.5))
for label, runs in (("L2 = 60 (paper)", nominal), ("L2 = 40", lower)):
    r = runs.results["arnn_dist"]
    ax.plot(r.time, r["controller.q_d[1]"] - r["plant.q[1]"], label=label)
ax.set(xlabel="t [s]", ylabel="e1 [rad]", title="ARNN, joint 1, fig4 scenario")
ax.legend()
fig.tight_layout()
assert np.all(np.isfinite(lower.results["arnn_dist"]["plant.q[1]"]))
