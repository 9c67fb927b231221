"""The paper's scenarios as data, and what turns them into results, metrics and figures.

:mod:`.closed_loop` (one closed loop as data, shared with the studies), :mod:`.scenarios` (the
cases as data), :mod:`.parameters` (the parameter vocabulary ``instance.name=value``),
:mod:`.experiment` (specs, FMUs, co-simulations and references for a loop; ``run_scenarios``),
:mod:`.experiment_file` (the TOML experiment files), :mod:`.metrics` (the comparison's numbers),
:mod:`.claims` (the paper's claims tested), :mod:`.learning` (what the networks learn),
:mod:`.plots` (the paper-style figures), :mod:`.text` (text that fits the terminal).
"""
