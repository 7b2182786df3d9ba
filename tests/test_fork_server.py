"""The local pool's fork server: its workers are forked from one warm interpreter (its
imports inherited, the parent's ``__main__`` not among them), a killed server takes its
workers with it and the pool starts another, and closing the pool ends them all."""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest
from processes import alive

from knee_testbed.runs.pool import LocalPool

pytestmark = pytest.mark.slow


def where(_: object) -> dict[str, object]:
    """In a worker: its parent, and whether the run's modules were there before this run."""
    return {
        "pid": os.getpid(),
        "ppid": os.getppid(),
        "warm": all(m in sys.modules for m in ("scipy.signal", "knee_testbed.runs.experiment")),
        "main": getattr(sys.modules.get("__main__"), "__file__", None),
    }


def wait_until_gone(pids: list[int], seconds: float = 10.0) -> list[int]:
    deadline = time.monotonic() + seconds
    while any(alive(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return [pid for pid in pids if alive(pid)]


def test_the_workers_are_forked_warm_from_one_server_not_from_this_process():
    with LocalPool(2) as pool:
        seen = dict(pool.map_unordered(where, [(str(k), k) for k in range(4)]))
        server = pool._server.process.pid
    assert {s["ppid"] for s in seen.values()} == {server} != {os.getpid()}
    assert len({s["pid"] for s in seen.values()}) == 2  # two workers, each reused
    assert all(s["warm"] for s in seen.values())
    assert all(s["main"] is None for s in seen.values())  # python -c: no script imported
    assert wait_until_gone([server, *(s["pid"] for s in seen.values())]) == []


def test_a_killed_server_takes_its_workers_and_the_pool_starts_another():
    with LocalPool(1) as pool:
        [(_, first)] = list(pool.map_unordered(where, [("a", 0)]))
        old = pool._server.process.pid
        os.kill(old, signal.SIGKILL)
        assert wait_until_gone([old, first["pid"]]) == []  # the idle worker exits too
        [(_, second)] = list(pool.map_unordered(where, [("b", 0)]))
        assert second["ppid"] == pool._server.process.pid != old


def test_a_server_that_cannot_start_loses_each_run_saying_so_and_the_next_one_serves(monkeypatch):
    from knee_testbed.runs import fork_server
    from knee_testbed.runs.execution import WorkerLostError

    with LocalPool(1) as pool:
        monkeypatch.setattr(fork_server, "SERVER_BOOT", "import sys; sys.exit(3)")
        lost = dict(pool.map_unordered(where, [("a", 0), ("b", 0)]))
        assert all(isinstance(error, WorkerLostError) for error in lost.values()), lost
        assert "fork server ended before it started a worker (exit status 3)" in str(lost["a"])
        monkeypatch.undo()
        [(_, served)] = list(pool.map_unordered(where, [("c", 0)]))
        assert served["warm"]
