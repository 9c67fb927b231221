"""What the interop tests build and run: the FMUs, the closed loop, its step and horizon.

Step and horizon: the paper's gains need a small communication step; in Jacobi order (one step
of extra delay) the loop with the ARNN diverges at h = 2e-5 s within a millisecond (the plant
FMU then returns fmi2Discard), and is stable at h = 1e-5 s, used here over 0.2 s (20000 steps).
The FMUs alone run at 1e-4 s over 0.2 s.
"""

from __future__ import annotations

import importlib

import numpy as np

#: model identifier -> (module, spec function); the plant takes the paper arm.
SPECS = {
    "ManipulatorPlant": ("plant.fmu_spec", "manipulator_spec"),
    "ARNNController": ("controller.fmu_spec", "arnn_spec"),
    "RBFNNController": ("controller.fmu_spec", "rbfnn_spec"),
    "BacksteppingController": ("controller.fmu_spec", "backstepping_spec"),
    "PDController": ("controller.fmu_spec", "pd_spec"),
}

N = 3
H_LOOP = 1e-5
N_LOOP = 20000
H_ALONE = 1e-4
N_ALONE = 2000

LOOP = ([f"plant.{v}[{i}] -> controller.{v}[{i}]" for v in ("q", "qd") for i in range(1, N + 1)]
        + [f"controller.tau[{i}] -> plant.tau[{i}]" for i in range(1, N + 1)])
#: The plant's state and the torque it integrates over the next step (its input tau).
PLANT_SIGNALS = [f"plant.{v}[{i}]" for v in ("q", "qd", "tau") for i in range(1, N + 1)]
#: Non-default parameters, so each comparison also shows the tool applies parameters: the plant
#: starts with q[2] = 0.05 rad (visible at t = 0), the controller's trajectory has an offset on
#: joint 2 (its torque at t = 0 changes by about L2 L1 offset = 96 N m).
PARAMETERS = {"plant": {"q0[2]": 0.05}, "controller": {"traj_offset[2]": 0.02}}


def model_spec(identifier: str):
    """The :class:`fmu_src.spec.ModelSpec` of one of :data:`SPECS`."""
    module, fn = SPECS[identifier]
    if identifier == "ManipulatorPlant":
        import plant

        return getattr(importlib.import_module(module), fn)(plant.paper_arm())
    return getattr(importlib.import_module(module), fn)()


def master_jacobi_run(fmus, parameters, h=H_LOOP, n_steps=N_LOOP, record=tuple(PLANT_SIGNALS)):
    """The project's master (:class:`cosim.master.cosimulation.CoSimulation`) in Jacobi order."""
    from cosim.master.cosimulation import CoSimulation

    with CoSimulation(fmus, LOOP, parameters) as sim:
        res = sim.run(h=h, t_stop=n_steps * h, scheme="jacobi", record=list(record), progress=False)
    return res


def assert_same(actual: dict, expected: dict, names, rtol: float = 1e-9, what: str = "") -> None:
    """Every signal equal to within ``rtol`` of the signal's largest magnitude."""
    for name in names:
        a, e = np.asarray(actual[name]), np.asarray(expected[name])
        assert a.shape == e.shape, f"{what} {name}: {a.shape} samples, expected {e.shape}"
        scale = max(1.0, float(np.max(np.abs(e))))
        err = float(np.max(np.abs(a - e)))
        assert err <= rtol * scale, f"{what} {name}: max difference {err:.3g} (scale {scale:.3g})"
