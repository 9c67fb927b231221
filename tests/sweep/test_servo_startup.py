"""The servo ARNN's start-up at its 1 ms design step: no torque at a limit after 0.2 s, no switching
between the limits, and the tracking after the transient that the design without its blend-in has.

Both runs are the record's (:func:`cosim.studies.record.startup_runs`: the FMUs co-simulated for 10 s,
Gauss-Seidel, every step recorded, the plant's torque input read): the design, and the design
before its start-up blend-in (``blend_time = 0`` and the adaptation rates of the damping 0.5). The
figures are counts of samples (exact comparisons against the clip's own value, the limit) and RMS
errors compared between the two runs of the same FMUs on the same machine.
"""

from __future__ import annotations

import pytest

from cosim.experiments.experiment import model_spec
from cosim.studies.record import startup_runs

from tests.shared_fmus import build_test_fmu

#: The design's RMS error over 5-10 s may exceed the unblended design's by at most this factor per
#: joint: the start-up must not be bought with tracking (measured 0.88, 0.95, 1.06).
RMS_FACTOR = 1.10


@pytest.fixture(scope="module")
def runs(paper_fmus):
    fmus = {**paper_fmus, "ARNNServoController": build_test_fmu(model_spec("ARNNServoController"))}
    return startup_runs(fmus, 10.0)


def test_the_design_never_reaches_a_limit_after_0_2_s_nor_switches_between_them(runs):
    for i, m in enumerate(runs["design"], start=1):
        assert m.at_limit_after == 0, (i, m)
        assert m.sign_changes == 0, (i, m)


def test_without_the_blend_in_the_start_up_rides_the_limits(runs):
    """What the criteria above catch: the design before its blend-in holds joints 1 and 2 at their
    limits after 0.2 s and switches between +limit and -limit."""
    before = runs["without_blend"]
    assert before[0].at_limit_after > 0 and before[1].at_limit_after > 0
    assert sum(m.sign_changes for m in before) > 0


def test_the_tracking_after_the_transient_is_kept(runs):
    for i, (a, b) in enumerate(zip(runs["design"], runs["without_blend"]), start=1):
        assert a.rms_error <= RMS_FACTOR * b.rms_error, (i, a.rms_error, b.rms_error)
