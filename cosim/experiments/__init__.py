"""The paper's scenarios as data, and what turns them into results, metrics and figures.

:mod:`.scenarios` (the cases as data), :mod:`.experiment` (specs, FMUs, co-simulations and
references for a scenario run), :mod:`.metrics` (the comparison's numbers), :mod:`.plots`
(the paper-style figures).
"""
