"""What a run leaves behind: the one result type and how files are written.

:mod:`.result` holds :class:`~cosim.results.result.SimulationResult` (time plus named signals with
units, saved and loaded); :mod:`.atomic` writes every file so that it is either complete or absent.
"""
