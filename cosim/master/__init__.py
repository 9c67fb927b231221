"""The co-simulation master: FMUs loaded and checked, connections, the fixed-step loop, references.

==========================  ================================================================
module                      what it holds
==========================  ================================================================
:mod:`.fmu`                 one FMU file loaded, checked and instantiated (FMPy underneath)
:mod:`.connections`         declared connections between instances, checked before a run
:mod:`.cosimulation`        :class:`~.cosimulation.CoSimulation`: initialisation and the fixed-step loop
:mod:`.fastloop`            the same loop compiled to C (same results, bit for bit)
:mod:`.reference`           the same closed loop without FMUs (monolithic and continuous)
:mod:`.ssp`                 the coupled system as an SSP 1.0 file for other tools
==========================  ================================================================

Importing this package imports none of them (no FMPy, no CasADi); import the module you need.
"""
