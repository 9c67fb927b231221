"""
A tiny step-size study
======================

How the PD loop depends on the communication step ``h``: a grid of halvings, each run's verdict
(:mod:`cosim.studies.verdict`), the observed order of the zero-order hold, and the stable set with
its guaranteed limit.  ``arnn-cosim sweep`` runs the full study (five loops, both schemes, 2 s grid
runs, the stable sets sampled densely with 10 s runs; ``--predict`` adds the linearised
prediction); this one is cut down to seconds.
"""

import os

from cosim.experiments.experiment import build_fmus
from cosim.studies.plan import Recording
from cosim.studies.sweep import default_loops, run_sweep
from cosim.studies.verdict import Thresholds

FMU_DIR = os.environ.get("ARNN_COSIM_FMU_DIR", "build/fmus")

# %%
# The PD loop of the scenarios, against the paper arm with the disturbance.
loops = [loop for loop in default_loops() if loop.key == "pd_dist"]
fmus = build_fmus({"ManipulatorPlant", "PDController"}, FMU_DIR)

# %%
# Steps ``4 ms * 2^-k`` so that successive halvings give the order; ``workers=1`` runs in this
# process (several workers need a script's ``if __name__ == "__main__":``).
study = run_sweep(loops, fmus, steps=[4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5], t_stop=0.5,
                  schemes=["gauss-seidel"], rtol=0.1, boundary_t_stop=0.5, workers=1,
                  recording=Recording(thresholds=Thresholds(t_settle=0.25)))
print(study.summary())

# %%
# One row per run.
for row in study.rows:
    print(f"{row.phase:9s} h = {row.h:.4g} s  {row.verdict}")
