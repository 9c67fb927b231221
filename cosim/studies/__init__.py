"""Step-size studies: what to run, running it (locally or on Dask), and what the runs say.

:mod:`.plan` (loops, variations and step grids as picklable data), :mod:`.runner` (one run in a
worker, the cache, the executors), :mod:`.stability` (a run's verdict, the boundary search, the
linearised prediction), :mod:`.convergence` (deviation and observed order), :mod:`.sweep` (a
whole study), :mod:`.plots` (its figures).
"""
