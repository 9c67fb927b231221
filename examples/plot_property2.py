"""
Property 2, proven
==================

Property 2 of the paper (eq. (3)): ``N = M' - 2C`` is skew-symmetric.  For the model derived
from the Lagrangian it is *proven* exactly (the CasADi graph of ``N + N^T``, with symbolic
parameters, replayed in sympy's polynomial ring with the sine and cosine of each argument as
indeterminates); the paper's printed model fails it, with a counterexample.
``arnn-cosim verify`` prints the same for every model.
"""

import plant

# %%
# The derived model of the paper's arm (point masses at the link tips).
arm = plant.paper_arm()
report = plant.verify_properties(arm)
p2 = report.property2
print(p2.verdict, "-", p2.method)
print(f"numerically: max ||N + N^T||_F = {p2.max_norm_N_plus_NT:.2g}")
assert p2.verdict == "PROVEN"

# %%
# The matrices as printed in the paper (for comparison only).
printed = plant.verify_properties(plant.printed_model())
print(printed.property2.verdict)
print(printed.property2.counterexample)
for note in printed.notes:
    print(note)
