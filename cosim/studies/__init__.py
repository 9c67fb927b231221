"""Step-size studies: what to run, running it (locally or on Dask), and what the runs say.

:mod:`.plan` (variations, step grids and cases as picklable data, over the closed loops of
:mod:`cosim.experiments.closed_loop`), :mod:`.runner` (one run in a worker, the cache, the
executors), :mod:`.row` (one run's typed row of the table), :mod:`.verdict` (the one definition
of a run's verdict: named criteria and the rule), :mod:`.stable_set` and :mod:`.search` (the
stable set: dense samples, every transition bisected, the guaranteed limit), :mod:`.prediction`
(the linearised communication step along the converged trajectory), :mod:`.convergence`
(deviation and observed order), :mod:`.sweep` (a whole study), :mod:`.plots` (its figures),
:mod:`.startup` (a saturated loop's start-up) and :mod:`.record` (the figures the documentation
quotes).
"""
