"""The co-simulation master: FMUs loaded and checked, connections, the fixed-step loop, references.

==========================  ================================================================
module                      what it holds
==========================  ================================================================
:mod:`.fmu`                 one FMU file loaded, checked and instantiated (FMPy underneath)
:mod:`.connections`         declared connections between instances, checked before a run
:mod:`.options`             a run's settings (step, stop time, scheme, recording), checked
:mod:`.plan`                the immutable exchange plan: input names, transfers, record layout
:mod:`.stepper`             a run's buffers and the Python stepper over them
:mod:`.fastloop`            the same stepper compiled to C (same results, bit for bit)
:mod:`.drive`               the choice of stepper and a run driven through it in chunks
:mod:`.events`              tunable parameters set during a run (:class:`~.events.ParameterEvent`)
:mod:`.divergence`          a stepper's stop turned into the variable and FMU responsible
:mod:`.run_result`          a run's signals, units and metadata
:mod:`.cosimulation`        :class:`~.cosimulation.CoSimulation`, which orchestrates them
:mod:`.reference`           the same closed loop without FMUs (monolithic and continuous)
:mod:`.ssp`                 the coupled system as an SSP 1.0 file for other tools
==========================  ================================================================

Importing this package imports none of them (no FMPy, no CasADi); import the module you need.
"""
