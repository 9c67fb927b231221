"""A study on a Dask cluster started as a user would (``dask scheduler``, two ``dask worker``
processes on localhost) gives the local run's rows, also when a worker is killed mid-study."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.studies import sweep
from cosim.studies.plan import Recording
from cosim.studies.sweep import run_sweep

pytest.importorskip("distributed", reason="dask[distributed] is needed for the Dask back end")

# the small study of the other back-end tests, run the same way here
from tests.sweep.test_sweep_parallel import _comparable as _rows, _study  # noqa: E402

DASK = Path(sys.executable).with_name("dask")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout=timeout) as c:
        c.wait_for_workers(n, timeout=timeout)


@pytest.fixture
def cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; killed at the end."""
    if not DASK.is_file():
        pytest.skip(f"the dask command line is not installed next to {sys.executable}")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=open(logs / "scheduler.log", "w"),
                              stderr=subprocess.STDOUT, env=env, start_new_session=True)]
    try:
        time.sleep(1.0)
        for i in range(2):
            procs.append(subprocess.Popen([str(DASK), "worker", address, "--nworkers", "1", "--nthreads", "1",
                                           "--no-dashboard", "--no-nanny"],
                                          stdout=open(logs / f"worker{i}.log", "w"), stderr=subprocess.STDOUT,
                                          env=env, start_new_session=True))
        _wait_for_workers(address, 2)
        yield address, procs
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


@pytest.mark.slow
def test_separate_process_cluster_gives_the_local_rows(cluster, paper_fmus):
    address, _ = cluster
    local = _study(paper_fmus, workers=1)
    remote = _study(paper_fmus, scheduler=address)
    assert remote.backend == f"dask {address}"
    assert _rows(remote) == _rows(local)


@pytest.mark.slow
def test_a_worker_killed_mid_study_is_survived(cluster, paper_fmus):
    """SIGKILL a worker while it runs runs of the study: the scheduler reruns the lost runs on the
    other worker, and the table is the local one.  The runs here are long enough (10 s of the PD
    loop at 1 ms down to 0.25 ms) that a watcher polling the scheduler sees a busy worker."""
    import threading

    from distributed import Client

    address, procs = cluster
    kw = dict(steps=[1e-3, 5e-4, 2.5e-4], t_stop=10.0, bisect=False, predict=False,
              recording=Recording(sample=1e-2))
    pd_loop = [lp for lp in sweep.default_loops() if lp.controller == "PDController"]
    local = run_sweep(pd_loop, paper_fmus, workers=1, **kw)
    by_pid = {p.pid: p for p in procs[1:]}
    killed = []
    stop = threading.Event()
    with Client(address, timeout=30) as observer:
        pid_of = observer.run(os.getpid)  # worker address -> pid

        def watch():
            while not stop.is_set() and not killed:
                busy = [(a, len(k)) for a, k in observer.processing().items() if k]
                if busy:
                    addr, n = busy[0]
                    os.killpg(pid_of[addr], signal.SIGKILL)
                    killed.append((pid_of[addr], n))
                time.sleep(0.002)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        try:
            remote = run_sweep(pd_loop, paper_fmus, scheduler=address, **kw)
        finally:
            stop.set()
            watcher.join(timeout=10)
    assert killed, "the watcher never saw a busy worker; nothing was killed"
    pid, lost = killed[0]
    assert lost >= 1 and by_pid[pid].wait(timeout=30) == -signal.SIGKILL
    assert all(r.ok for r in remote.rows), [(r.key, r.error) for r in remote.rows if not r.ok]
    (rows_r, groups_r), (rows_l, groups_l) = _rows(remote), _rows(local)
    diffs = [(a["key"], k, a.get(k), b.get(k)) for a, b in zip(rows_r, rows_l) for k in {**a, **b}
             if a.get(k) != b.get(k)]
    assert not diffs, diffs[:5]
    assert (rows_r, groups_r) == (rows_l, groups_l)
