"""What a stepper's :class:`~cosim.master.stepper.Stop` means for a user: a :class:`~cosim.results.result.Divergence`.

:func:`diagnose` turns the stop (step, reason, instance index, FMI call and status) into the
time, the FMU and the variable responsible, the offending value and the FMU's own log:

* a value beyond the bound or non-finite: the first such connected input of the instance, then
  its recorded variables; a connected input is blamed on the FMU that produced it (its source);
* an FMI error status: the instance that returned it, and the input that drove it there when
  one of its inputs is non-finite or beyond the bound.

The instances' logs must still hold the run's messages: diagnose before an instance is reset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from cosim.master.fmu import FMUInstance, status_name
from cosim.master.plan import ExchangePlan
from cosim.master.stepper import StepState, Stop
from cosim.results.result import Divergence, split_qualified


def diagnose(stop: Stop, plan: ExchangePlan, state: StepState, instances: Sequence[FMUInstance]) -> Divergence:
    """The :class:`~cosim.results.result.Divergence` of ``stop`` (see the module docstring)."""
    by_name = {inst.name: inst for inst in instances}
    i = stop.instance
    inst = instances[i]
    inputs = list(zip(plan.inputs[i], list(state.in_buf[i])[: state.in_n[i]]))
    variable, value = "", None
    if stop.reason in ("non-finite", "bound"):
        candidates = [(rc.connection.dst_var, x) for rc, x in inputs]
        layout = plan.record_layout
        for j, (a, b) in enumerate(state.rec_cols):
            if state.rec_inst[j] == i:
                candidates += [(split_qualified(layout[c])[1], x) for c, x in zip(range(a, b), list(state.rec_view[j]))]
        for name, x in candidates:
            if not abs(x) < state.bound:
                variable, value = name, float(x)
                source = plan.source(inst.name, name)  # name the FMU that produced it
                if source is not None:
                    variable, inst = source.src_var, by_name[source.src]
                break
    else:
        worst = max(inputs, key=lambda cx: abs(cx[1]) if math.isfinite(cx[1]) else math.inf, default=None)
        if worst is not None and not abs(worst[1]) < state.bound:
            variable, value = worst[0].connection.dst_var, float(worst[1])
    message = inst.recent_log(min_status=1)
    call = ""
    if stop.reason == "fmi-status":
        call = f"{stop.call} returned {status_name(stop.status)}"
        if variable:
            src = plan.source(inst.name, variable)
            call += f" with input {variable} = {value:.4g} (from {src.src}.{src.src_var})"
    return Divergence(time=state.t0 + stop.k * state.h, step=stop.k, instance=inst.name, variable=variable,
                      value=value, reason=stop.reason, message=message, call=call)
