"""Streaming recorded rows to an .npy file: format, bounds of the row buffer, and a streamed fast
run that holds exactly the rows of an in-memory Python-loop run."""

from __future__ import annotations

import numpy as np
import pytest

from fastloop_helpers import python_loop, run_with


def test_rows_round_trip_through_a_standard_npy_file(tmp_path, rng):
    from cosim.master.fastloop.stream import HEADER_BYTES, RowStream

    times, rows = rng.standard_normal(37), rng.standard_normal((37, 5))
    with RowStream(tmp_path / "r.npy", 5) as s:
        s.append(times[:10], rows[:10])
        s.append(times[10:10], rows[10:10])
        s.append(times[10:], rows[10:])
    data = np.load(tmp_path / "r.npy")  # numpy's own reader, not ours
    assert data.shape == (37, 6) and data.dtype == np.float64
    assert np.array_equal(data[:, 0], times) and np.array_equal(data[:, 1:], rows)
    assert (tmp_path / "r.npy").stat().st_size == HEADER_BYTES + 37 * 6 * 8


def test_an_unclosed_stream_reads_back_as_zero_rows_and_an_empty_one_closes_cleanly(tmp_path):
    from cosim.master.fastloop.stream import RowStream

    s = RowStream(tmp_path / "r.npy", 3)
    s.append(np.zeros(4), np.ones((4, 3)))
    s._file.flush()  # as if the process were killed now
    assert np.load(tmp_path / "r.npy").shape == (0, 4)
    s.close()
    assert np.load(tmp_path / "r.npy").shape == (4, 4)
    assert RowStream(tmp_path / "e.npy", 3).close().shape == (0, 4)


def test_a_block_of_the_wrong_width_is_refused(tmp_path):
    from cosim.errors import CosimError
    from cosim.master.fastloop.stream import RowStream

    with RowStream(tmp_path / "r.npy", 3) as s, pytest.raises(CosimError, match=r"shape \(2, 2\), expected \(2, 3\)"):
        s.append(np.zeros(2), np.zeros((2, 2)))


@pytest.mark.parametrize("every", [1, 2, 7, 100])
def test_chunk_rows_is_enough_for_any_chunk(every):
    """Against the exact count of rows_recorded for every chunk start (including the last point)."""
    from cosim.master.fastloop import rows_recorded
    from cosim.master.fastloop.stream import chunk_rows

    chunk = 50

    class P:
        n_steps, record_every = 333, every

    need = max(rows_recorded(P, k, min(k + chunk, P.n_steps + 1)) for k in range(0, P.n_steps + 1))
    assert chunk_rows(chunk, every) >= need
    assert chunk_rows(chunk, every) <= need + 1


def test_a_streamed_fast_run_holds_the_rows_of_the_in_memory_python_run(toy_fmus, tmp_path, fast_library):
    """Drained after every chunk (uneven chunks, so the row buffer restarts mid-stride)."""
    from cosim.master.fastloop import advance_fast
    from cosim.master.fastloop.stream import RowStream, drain
    from tests.cosim.toy_loop import CONNECTIONS

    record = ["plant.q[1]", "plant.qdd[1]", "controller.tau[1]"]
    streams = []

    def streamed(plan, k_begin, k_end):
        if not streams:
            streams.append(RowStream(tmp_path / "rows.npy", plan.rows.shape[1]))
        for a in range(k_begin, k_end, 777):
            stop = advance_fast(plan, a, min(a + 777, k_end))
            assert plan.n_rows <= 777 // 7 + 2  # the buffer never holds more than one chunk
            drain(plan, streams[0])
            if stop is not None:
                return stop
        return None

    kw = dict(h=1e-3, t_stop=5.0, record=record, record_every=7)
    ref, _ = run_with(python_loop(), toy_fmus, CONNECTIONS, **kw)
    run_with(streamed, toy_fmus, CONNECTIONS, **kw)
    data = streams[0].close()
    assert isinstance(data, np.memmap)
    assert np.array_equal(data[:, 0], ref.time)
    for j, name in enumerate(record):
        assert np.array_equal(data[:, 1 + j], ref[name]), name


def _streaming_master():
    import inspect

    from cosim.master.cosimulation import CoSimulation

    if "stream" not in inspect.signature(CoSimulation.run).parameters:
        pytest.skip("this cosim.master.cosimulation has no run(stream=...) option yet (the hook that calls cosim.master.fastloop.stream)")


@pytest.mark.parametrize("stepper", ["python", "fast"])
def test_a_streamed_master_run_equals_the_in_memory_run(toy_fmus, tmp_path, stepper):
    _streaming_master()
    from cosim.master.cosimulation import CoSimulation
    from tests.cosim.toy_loop import CONNECTIONS

    record = ["plant.q[1]", "plant.qdd[1]", "controller.tau[1]"]
    kw = dict(h=1e-4, t_stop=5.0, record=record, record_every=3, progress=False)  # 50 000 steps: 3 chunks
    with CoSimulation(toy_fmus, CONNECTIONS, stepper=stepper) as sim:
        ref = sim.run(**kw)
        res = sim.run(stream=tmp_path / "rows.npy", **kw)
    assert res.metadata["stream"] == str(tmp_path / "rows.npy") and ref.metadata["stream"] is None
    assert isinstance(res.time.base, np.memmap) or isinstance(res.time, np.memmap)
    assert np.array_equal(res.time, ref.time) and len(res) == 50000 // 3 + 2
    for name in record:
        assert np.array_equal(res[name], ref[name]), name
    back = np.load(tmp_path / "rows.npy")
    assert np.array_equal(back[:, 0], ref.time) and np.array_equal(back[:, 2], ref["plant.qdd[1]"])


def test_a_streamed_diverging_run_keeps_its_partial_rows(toy_fmus, tmp_path):
    _streaming_master()
    from cosim.master.cosimulation import CoSimulation
    from tests.cosim.toy_loop import CONNECTIONS

    kw = dict(h=0.05, t_stop=100.0, bound=1e6, record=["plant.q[1]", "controller.tau[1]"], progress=False)
    with CoSimulation(toy_fmus, CONNECTIONS, {"controller": {"kp": 4000.0}}) as sim:
        ref = sim.run(**kw)
        res = sim.run(stream=tmp_path / "d.npy", **kw)
    assert ref.diverged and res.divergence == ref.divergence
    assert np.array_equal(res.time, ref.time) and np.array_equal(res["controller.tau[1]"], ref["controller.tau[1]"])
