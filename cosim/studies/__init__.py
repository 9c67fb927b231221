"""Step-size studies: what to run, running it (locally or on Dask), and what the runs say.

:mod:`.plan` (variations, step grids and cases as picklable data, over the closed loops of
:mod:`cosim.experiments.closed_loop`), :mod:`.runner` (one run in a worker, the cache, the
executors), :mod:`.row` (one run's typed row of the table), :mod:`.stability` (a run's verdict,
the boundary search, the linearised prediction), :mod:`.convergence` (deviation and observed
order), :mod:`.sweep` (a whole study), :mod:`.plots` (its figures).
"""
