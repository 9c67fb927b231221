"""The statistics window's count of points at a limit (``stats_limits``): every step, both steppers."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.errors import CosimError
from cosim.master.cosimulation import CoSimulation
from tests.cosim.toy_loop import CONNECTIONS


@pytest.mark.parametrize("stepper", ["python", "fast"])
def test_points_at_a_limit_are_counted_at_every_step(toy_fmus, stepper):
    if stepper == "fast":
        from cosim.master.fastloop import available

        if not available():
            pytest.skip("the compiled loop cannot be built here (no C compiler?)")
    with CoSimulation(toy_fmus, CONNECTIONS, stepper=stepper) as sim:
        dense = sim.run(h=1e-3, t_stop=1.0, record=["plant.tau[1]", "plant.q[1]"], stats_from=0.25)
        tau = dense["plant.tau[1]"][dense.time >= 0.25 - 1e-12]
        limit = float(np.quantile(np.abs(tau), 0.7))  # about 30 % of the window's points at or beyond it
        limits = {"plant.tau[1]": limit}
        dense = sim.run(h=1e-3, t_stop=1.0, record=["plant.tau[1]"], stats_from=0.25, stats_limits=limits)
        sparse = sim.run(h=1e-3, t_stop=1.0, record=["plant.tau[1]"], stats_from=0.25, stats_limits=limits,
                         record_every=10)
    by_hand = int(np.sum(np.abs(tau) >= limit))
    assert 0 < by_hand < len(tau)
    s = dense.metadata["window"]["signals"]
    assert s["plant.tau[1]"]["at_limit"] == by_hand and s["plant.tau[1]"]["limit"] == limit
    assert sparse.metadata["window"] == dense.metadata["window"]  # counted between recorded rows too
    assert "at_limit" not in s["controller.q[1]"]  # no limit given: no count


def test_a_limit_on_a_name_that_is_not_a_connected_input_is_refused(toy_fmus):
    with CoSimulation(toy_fmus, CONNECTIONS) as sim:
        with pytest.raises(CosimError, match=r"controller.tau\[1\] is not a connected input; did you mean"):
            sim.run(h=1e-3, t_stop=0.1, stats_from=0.0, stats_limits={"controller.tau[1]": 1.0})
        with pytest.raises(CosimError, match="give stats_from as well"):
            sim.run(h=1e-3, t_stop=0.1, stats_limits={"plant.tau[1]": 1.0})
        with pytest.raises(CosimError, match=r"must be a number > 0"):
            sim.run(h=1e-3, t_stop=0.1, stats_from=0.0, stats_limits={"plant.tau[1]": -1.0})
