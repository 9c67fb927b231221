"""Building and loading the compiled loop, what it refuses, and Ctrl-C during a fast run."""

from __future__ import annotations

import ctypes
import signal
from pathlib import Path

import numpy as np
import pytest

from fastloop_helpers import python_loop, run_with


@pytest.fixture
def fresh_build(tmp_path, monkeypatch):
    """An empty cache folder and no library loaded yet in this process (restored afterwards)."""
    from cosim.master.fastloop import build

    monkeypatch.setenv(build.CACHE_ENV, str(tmp_path))
    build.library.cache_clear()
    yield build
    build.library.cache_clear()


def test_no_compiler_is_a_clear_error_and_available_says_no(fresh_build, monkeypatch):
    from cosim.master.fastloop import FastLoopUnavailable, available

    from cosim.master.fastloop import unavailable_reason

    monkeypatch.setenv("CC", "no-such-compiler-cosim")
    with pytest.raises(FastLoopUnavailable, match="no-such-compiler-cosim.*not found.*install gcc"):
        fresh_build.library()
    assert available() is False
    assert "no-such-compiler-cosim" in unavailable_reason()


def test_an_unwritable_cache_folder_is_a_clear_error(fresh_build, monkeypatch, tmp_path):
    from cosim.master.fastloop import FastLoopUnavailable, available

    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("")
    monkeypatch.setenv(fresh_build.CACHE_ENV, str(not_a_dir / "sub"))
    with pytest.raises(FastLoopUnavailable, match=r"cannot write the compiled .* set ARNN_COSIM_FASTLOOP_DIR"):
        fresh_build.library()
    assert available() is False


def test_a_compile_error_names_the_command_and_the_compiler_output(fresh_build, monkeypatch, tmp_path):
    from cosim.master.fastloop import FastLoopUnavailable

    bad = tmp_path / "loop.c"
    bad.write_text("this is not C;\n")
    monkeypatch.setattr(fresh_build, "SOURCE", bad)
    with pytest.raises(FastLoopUnavailable, match=r"compiling .* failed \(exit [1-9].*\n.*gcc.*loop\.c.*\n.*error"):
        fresh_build.build()
    assert list(tmp_path.glob("*.so")) == []  # no half-written library left behind


def test_built_once_into_the_cache_keyed_by_source_and_flags(fresh_build, tmp_path, monkeypatch, fast_library):
    path = fresh_build.build()
    assert path.parent == tmp_path and [p.name for p in tmp_path.glob("*.so")] == [path.name]
    mtime = path.stat().st_mtime_ns
    assert fresh_build.build() == path and path.stat().st_mtime_ns == mtime  # reused, not rebuilt
    lib = fresh_build.library()
    assert hasattr(lib, "fl_advance")
    monkeypatch.setattr(fresh_build, "CFLAGS", (*fresh_build.CFLAGS, "-DCOSIM_OTHER_FLAGS"))
    assert fresh_build.library_path() != path  # different flags: a different file


def test_an_unusable_cache_home_falls_back_to_the_temp_dir(monkeypatch, tmp_path):
    """XDG_CACHE_HOME names a file, so the cache folder cannot be created (even by root)."""
    import tempfile

    from cosim.master.fastloop import build

    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("")
    monkeypatch.delenv(build.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(not_a_dir))
    where = build.cache_dir()
    assert where.parent == Path(tempfile.gettempdir()) and where.name.startswith("arnn-cosim-fastloop-")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert build.cache_dir() == tmp_path / "cache" / "arnn-cosim" / "fastloop"


def _toy_plan(toy_fmus):
    """A real plan from a short toy run (its FMUs are freed afterwards: use only without FMI calls)."""
    from tests.cosim.toy_loop import CONNECTIONS

    captured = {}

    def capture(plan, k_begin, k_end):
        captured["plan"] = plan
        return python_loop()(plan, k_begin, k_end)

    run_with(capture, toy_fmus, CONNECTIONS, h=1e-3, t_stop=0.01, record=["plant.q[1]"])
    return captured["plan"]


def test_python_stand_ins_for_fmi_functions_are_unsupported(toy_fmus, fast_library):
    from cosim.master.fastloop import FastLoopUnsupported, advance_fast

    plan = _toy_plan(toy_fmus)
    plan.do_step = [lambda *a: 0 for _ in plan.do_step]
    plan._fastloop = None
    with pytest.raises(FastLoopUnsupported, match="the step function of plant is function, not a C function pointer"):
        advance_fast(plan, 0, 1)


def test_result_arrays_too_small_for_the_steps_are_refused_before_any_call(toy_fmus, fast_library):
    from cosim.master.fastloop import FastLoopUnsupported, advance_fast

    plan = _toy_plan(toy_fmus)
    plan._fastloop = None
    plan.rows, plan.times, plan.n_rows = np.empty((3, plan.rows.shape[1])), np.empty(3), 0
    with pytest.raises(FastLoopUnsupported, match="has 3 rows, 0 of them used; steps 0 to 11 record 11 more"):
        advance_fast(plan, 0, plan.n_steps + 1)
    plan.rows = np.asfortranarray(np.empty((20, 2)))
    with pytest.raises(FastLoopUnsupported, match="C-contiguous float64"):
        advance_fast(plan, 0, 0)
    with pytest.raises(ValueError, match="k_end <= n_steps"):
        advance_fast(plan, 0, plan.n_steps + 2)


@pytest.mark.parametrize("every", [1, 3, 7, 10, 11, 50])
def test_rows_recorded_counts_the_rows_the_python_loop_records(every):
    """Against a direct count over k: multiples of every, and the last point."""

    class P:
        n_steps, record_every = 10, every

    from cosim.master.fastloop import rows_recorded

    for a in range(12):
        for b in range(a, 12):
            expected = sum(1 for k in range(a, b) if k % every == 0 or k == 10)
            assert rows_recorded(P, a, b) == expected, (a, b)


def test_ctrl_c_during_a_fast_run_leaves_a_valid_partial_result(toy_fmus, fast_library):
    from cosim.master.fastloop import advance_fast
    from tests.cosim.toy_loop import CONNECTIONS

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.3)
        res, stops = run_with(advance_fast, toy_fmus, CONNECTIONS, h=1e-4, t_stop=10000.0,
                              record=["plant.q[1]", "controller.tau[1]"], record_every=3)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert res.interrupted and not res.diverged and 2 < len(res) < 10000.0 / 3e-4
    np.testing.assert_array_equal(res.time, (np.arange(len(res)) * 3) * 1e-4)
    assert all(np.all(np.isfinite(res[n])) for n in res.signals)


def test_the_ctypes_structures_have_the_c_compilers_layout(fast_library):
    """Sizes and offsets from the compiled library's own sizeof/offsetof (a mismatch would corrupt memory)."""
    from cosim.master.fastloop import binding

    binding.check_layout(fast_library)
    fast_library.fl_layout.restype = ctypes.c_size_t
    assert [fast_library.fl_layout(i) for i in range(len(binding.LAYOUT))] == [f() for f in binding.LAYOUT]
    assert fast_library.fl_layout(5) > 0 and fast_library.fl_layout(99) == 0


def test_a_layout_mismatch_is_refused(fast_library, monkeypatch):
    from cosim.master.fastloop import FastLoopUnavailable, binding

    monkeypatch.setattr(binding, "LAYOUT", (*binding.LAYOUT[:-1], lambda: 12345))
    with pytest.raises(FastLoopUnavailable, match=rf"layout differs .* items \[{len(binding.LAYOUT) - 1}\]"):
        binding.check_layout(fast_library)


def test_the_master_falls_back_with_a_warning_that_names_the_cause(fresh_build, monkeypatch, toy_fmus):
    from cosim.master.fastloop import FastLoopUnavailable
    from cosim.master.cosimulation import CoSimulation
    from tests.cosim.toy_loop import CONNECTIONS

    monkeypatch.setenv("CC", "no-such-compiler-cosim")
    with pytest.warns(RuntimeWarning, match="not available here .*no-such-compiler-cosim.*Python stepper"):
        with CoSimulation(toy_fmus, CONNECTIONS) as sim:
            assert sim.stepper.name == "python"
    with pytest.raises(FastLoopUnavailable, match="no-such-compiler-cosim.*use stepper='python'"):
        CoSimulation(toy_fmus, CONNECTIONS, stepper="fast")
