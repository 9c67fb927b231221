"""Pinocchio's model of a named robot, built from the same URDF file by Pinocchio's own parser.

Nothing of :mod:`plant` is used to build it except the table's choices (the file, the tool link,
the locked joints): the locked joints go through ``pinocchio.buildReducedModel`` and the payload
is Pinocchio's ``Inertia`` of a point mass at the tool frame's placement in its parent joint, as
Pinocchio's parser reads them.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip(
    "pinocchio", reason="the spatial plant's reference is Pinocchio: pip install pin (setup.sh installs it)")


def pinocchio_model(name: str, payload: float = 0.0):
    """Pinocchio's model of ``plant.robot(name)`` with ``payload`` kg at its tool frame."""
    from plant.robots import ROBOTS, urdf_path

    entry = ROBOTS[name]
    model = pin.buildModelFromUrdf(str(urdf_path(name)))
    if entry.lock:
        q_ref = pin.neutral(model)
        for joint, value in entry.lock.items():
            q_ref[model.joints[model.getJointId(joint)].idx_q] = value
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in entry.lock], q_ref)
    if payload:
        frame = model.frames[model.getFrameId(entry.tool)]
        point = pin.Inertia(payload, frame.placement.translation, np.zeros((3, 3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + point
    return model


def configuration(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector for joint angles ``q``: an unbounded (continuous) joint
    is stored as ``(cos q, sin q)``."""
    out = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        angle = q[joint.idx_v]
        out.extend((np.cos(angle), np.sin(angle)) if joint.nq == 2 else (angle,))
    return np.array(out)


def terms(model, data, q, qd, tau):
    """Pinocchio's ``M`` (both triangles), ``C`` (``computeCoriolisMatrix``), ``G`` and ``aba``."""
    qp = configuration(model, q)
    M = pin.crba(model, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    C = pin.computeCoriolisMatrix(model, data, qp, qd).copy()
    G = pin.computeGeneralizedGravity(model, data, qp).copy()
    qdd = pin.aba(model, data, qp, qd, tau).copy()
    return M, C, G, qdd
